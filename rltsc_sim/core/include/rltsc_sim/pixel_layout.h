#pragma once

// The one conversion from the renderer's pixel layout (rows top first, each
// pixel's channels together: HWC) to the learner's (one plane per channel:
// CHW), shared by the agent's frame stack and its replay buffer.

#include <cstdint>

namespace rltsc_sim {

/// `hwc` holds height * width * channels bytes; `chw` receives as many.
inline void hwc_to_chw(const std::uint8_t* hwc, std::int64_t height, std::int64_t width,
                       std::int64_t channels, std::uint8_t* chw) {
  const std::int64_t pixels = height * width;
  for (std::int64_t p = 0; p < pixels; ++p) {
    for (std::int64_t c = 0; c < channels; ++c) chw[c * pixels + p] = hwc[p * channels + c];
  }
}

}  // namespace rltsc_sim
