#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rltsc_sim/image.h"

namespace rltsc_sim {

/// `image` as the bytes of an 8-bit RGB PNG (what a CompressedImage with
/// format "png" carries). Throws std::runtime_error for an empty image.
std::vector<std::uint8_t> encode_png(const Image& image);

/// Writes `image` as an 8-bit RGB PNG. Throws std::runtime_error naming the
/// path if the file cannot be written.
void write_png(const std::string& path, const Image& image);

}  // namespace rltsc_sim
