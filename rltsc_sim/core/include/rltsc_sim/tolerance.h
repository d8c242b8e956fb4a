#pragma once

namespace rltsc_sim {

/// Shape of the fall-off of tolerance() outside its bounds.
enum class Sigmoid {
  kGaussian,
  kHyperbolic,
  kLongTail,
  kReciprocal,
  kCosine,
  kLinear,
  kQuadratic,
  kTanhSquared,
};

/// The control suite's soft indicator of x lying in [lower, upper].
///
/// Returns 1 inside the bounds. Outside, with d the distance to the nearest
/// bound divided by `margin`, returns s(d) where s(0) = 1 and
/// s(1) = value_at_margin. With margin == 0 it is a hard indicator (0 outside).
/// Bounds may be infinite. Throws std::invalid_argument on lower > upper,
/// margin < 0, or a value_at_margin outside the sigmoid's admissible range
/// ((0, 1) in general; [0, 1) for cosine, linear and quadratic).
double tolerance(double x, double lower, double upper, double margin = 0.0,
                 Sigmoid sigmoid = Sigmoid::kGaussian, double value_at_margin = 0.1);

/// s(d) for d >= 0 as described above; exposed for tests.
double sigmoid_value(double d, Sigmoid sigmoid, double value_at_margin);

}  // namespace rltsc_sim
