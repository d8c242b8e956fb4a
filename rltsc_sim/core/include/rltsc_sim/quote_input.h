#pragma once

#include <cstdio>
#include <string>

namespace rltsc_sim {

/// `text` in single quotes for an error message: control bytes as \xNN, and
/// a long text cut to its first 60 characters with its length, so that a
/// reply never echoes megabytes of bad input back.
inline std::string quote_input(const std::string& text) {
  constexpr std::size_t kShown = 60;
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < kShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02x", c);
      out += escaped;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (text.size() > kShown) return out + "...' (" + std::to_string(text.size()) + " characters)";
  return out + "'";
}

}  // namespace rltsc_sim
