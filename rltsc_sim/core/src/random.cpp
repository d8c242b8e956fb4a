#include "rltsc_sim/random.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace rltsc_sim {

double Random::unit() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

double Random::uniform(double lower, double upper) { return lower + (upper - lower) * unit(); }

double Random::normal() {
  // 1 - unit() lies in (0, 1], so the log is finite.
  const double u1 = 1.0 - unit();
  const double u2 = unit();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

std::string Random::state() const {
  std::ostringstream out;
  out << engine_;
  return out.str();
}

void Random::set_state(const std::string& state) {
  std::istringstream in(state);
  std::mt19937_64 engine;
  in >> engine;
  if (in.fail()) throw std::invalid_argument("Random: not a serialised mt19937_64 state");
  engine_ = engine;
}

}  // namespace rltsc_sim
