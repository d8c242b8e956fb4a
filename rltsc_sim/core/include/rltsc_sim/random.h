#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace rltsc_sim {

/// Seeded random source for episode resets.
///
/// Draws are computed from the raw 64-bit engine output by this class (not by
/// std:: distributions, whose algorithms differ between standard libraries and
/// which cache values outside the engine state), so the whole state is the
/// engine's and save/restore is exact.
class Random {
 public:
  explicit Random(std::uint64_t seed = 0) : engine_(seed) {}

  void seed(std::uint64_t seed) { engine_.seed(seed); }

  /// Uniform in [lower, upper).
  double uniform(double lower, double upper);
  /// Standard normal N(0, 1) (Box-Muller, one value per call).
  double normal();

  /// Serialised engine state; set_state(state()) restores it exactly.
  std::string state() const;
  /// Throws std::invalid_argument if `state` is not a serialised engine.
  void set_state(const std::string& state);

 private:
  double unit();  // uniform in [0, 1), 53 bits
  std::mt19937_64 engine_;
};

}  // namespace rltsc_sim
