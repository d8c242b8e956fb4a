#include "rltsc_sim/tolerance.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace rltsc_sim {
namespace {

bool allows_zero_at_margin(Sigmoid sigmoid) {
  return sigmoid == Sigmoid::kCosine || sigmoid == Sigmoid::kLinear || sigmoid == Sigmoid::kQuadratic;
}

void check_value_at_margin(Sigmoid sigmoid, double v) {
  const bool ok = allows_zero_at_margin(sigmoid) ? (v >= 0 && v < 1) : (v > 0 && v < 1);
  if (!ok) {
    throw std::invalid_argument("tolerance: value_at_margin " + std::to_string(v) +
                                " is outside the range this sigmoid admits");
  }
}

}  // namespace

double sigmoid_value(double d, Sigmoid sigmoid, double v) {
  check_value_at_margin(sigmoid, v);
  switch (sigmoid) {
    case Sigmoid::kGaussian:
      return std::pow(v, d * d);
    case Sigmoid::kHyperbolic:
      return 1.0 / std::cosh(d * std::acosh(1.0 / v));
    case Sigmoid::kLongTail:
      return 1.0 / (1.0 + (1.0 / v - 1.0) * d * d);
    case Sigmoid::kReciprocal:
      return 1.0 / (1.0 + (1.0 / v - 1.0) * std::abs(d));
    case Sigmoid::kCosine: {
      const double c = std::acos(2.0 * v - 1.0) / M_PI;
      const double cd = c * d;
      return std::abs(cd) < 1.0 ? (1.0 + std::cos(M_PI * cd)) / 2.0 : 0.0;
    }
    case Sigmoid::kLinear: {
      const double cd = (1.0 - v) * d;
      return std::abs(cd) < 1.0 ? 1.0 - cd : 0.0;
    }
    case Sigmoid::kQuadratic: {
      const double cd = std::sqrt(1.0 - v) * d;
      return std::abs(cd) < 1.0 ? 1.0 - cd * cd : 0.0;
    }
    case Sigmoid::kTanhSquared: {
      const double t = std::tanh(d * std::atanh(std::sqrt(1.0 - v)));
      return 1.0 - t * t;
    }
  }
  throw std::invalid_argument("tolerance: unknown sigmoid");
}

double tolerance(double x, double lower, double upper, double margin, Sigmoid sigmoid,
                 double value_at_margin) {
  if (lower > upper) throw std::invalid_argument("tolerance: lower bound above upper bound");
  if (margin < 0) throw std::invalid_argument("tolerance: margin must be >= 0");
  if (x >= lower && x <= upper) return 1.0;
  if (margin == 0) return 0.0;
  const double distance = (x < lower ? lower - x : x - upper) / margin;
  return sigmoid_value(distance, sigmoid, value_at_margin);
}

}  // namespace rltsc_sim
