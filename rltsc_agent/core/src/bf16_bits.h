#pragma once

// bfloat16 conversions on the bits, for the core's own loops: plain integer
// operations the compiler can vectorise, where c10::BFloat16's conversion
// goes value by value.

#include <cmath>
#include <cstdint>
#include <cstring>

namespace rltsc_agent {

/// fp32 -> bf16, rounded to nearest even: c10's rule for every finite value
/// and infinity. NaN is left to the caller (the sum can carry it to infinity).
inline std::uint16_t bf16_bits_of_finite(float value) {
  std::uint32_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  bits += 0x7FFFu + ((bits >> 16) & 1u);
  return static_cast<std::uint16_t>(bits >> 16);
}

/// fp32 -> bf16 as c10 rounds it, NaN included (a quiet NaN).
inline std::uint16_t bf16_bits(float value) {
  return std::isnan(value) ? std::uint16_t{0x7FC0} : bf16_bits_of_finite(value);
}

/// bf16 -> fp32, exact.
inline float float_of_bf16_bits(std::uint16_t bits) {
  const std::uint32_t wide = static_cast<std::uint32_t>(bits) << 16;
  float value;
  std::memcpy(&value, &wide, sizeof value);
  return value;
}

}  // namespace rltsc_agent
