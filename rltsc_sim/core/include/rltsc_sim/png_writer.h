#pragma once

#include <string>

#include "rltsc_sim/image.h"

namespace rltsc_sim {

/// Writes `image` as an 8-bit RGB PNG. Throws std::runtime_error naming the
/// path if the file cannot be written.
void write_png(const std::string& path, const Image& image);

}  // namespace rltsc_sim
