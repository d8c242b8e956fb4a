#pragma once

#include <cstdint>
#include <vector>

namespace rltsc_sim {

/// An 8-bit RGB image, rows top first, pixels interleaved (sensor_msgs rgb8).
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< height * width * 3 bytes

  bool empty() const { return rgb.empty(); }
  bool operator==(const Image& other) const {
    return width == other.width && height == other.height && rgb == other.rgb;
  }
};

}  // namespace rltsc_sim
