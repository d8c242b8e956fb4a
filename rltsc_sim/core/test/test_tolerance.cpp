#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "rltsc_sim/statistics.h"
#include "rltsc_sim/tolerance.h"

using rltsc_sim::mean_and_std;
using rltsc_sim::MeanStd;
using rltsc_sim::Sigmoid;
using rltsc_sim::tolerance;

namespace {

const Sigmoid kAll[] = {Sigmoid::kGaussian, Sigmoid::kHyperbolic, Sigmoid::kLongTail,  Sigmoid::kReciprocal,
                        Sigmoid::kCosine,   Sigmoid::kLinear,     Sigmoid::kQuadratic, Sigmoid::kTanhSquared};

TEST(Statistics, MeanAndPopulationStd) {
  const MeanStd s = mean_and_std({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // (2.25 + 0.25 + 0.25 + 2.25) / 4
  EXPECT_DOUBLE_EQ(mean_and_std({7.0}).std, 0.0);
  EXPECT_DOUBLE_EQ(mean_and_std({}).mean, 0.0);
}

TEST(Tolerance, OneInsideBounds) {
  for (Sigmoid s : kAll) {
    EXPECT_EQ(tolerance(0.3, 0.0, 1.0, 0.5, s), 1.0);
    EXPECT_EQ(tolerance(1.0, 0.0, 1.0, 0.5, s), 1.0);  // bounds are inclusive
  }
}

TEST(Tolerance, ValueAtMarginIsReachedAtOneMargin) {
  for (Sigmoid s : kAll) {
    EXPECT_NEAR(tolerance(1.5, 0.0, 1.0, 0.5, s, 0.1), 0.1, 1e-12);
    EXPECT_NEAR(tolerance(-0.5, 0.0, 1.0, 0.5, s, 0.1), 0.1, 1e-12);
  }
}

// Values at half a margin outside the bounds, v = 0.1, worked by hand:
// gaussian 0.1^0.25; long tail 1/(1 + 9/4); reciprocal 1/(1 + 9/2);
// linear 1 - 0.9/2; quadratic 1 - 0.9/4; the others from their closed forms.
TEST(Tolerance, HalfMarginValues) {
  const double x = 1.25, margin = 0.5;
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kGaussian), 0.5623413251903491, 1e-12);
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kHyperbolic), 0.42640143271122083, 1e-12);
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kLongTail), 1.0 / 3.25, 1e-12);
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kReciprocal), 1.0 / 5.5, 1e-12);
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kCosine), 0.658113883008419, 1e-12);
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kLinear), 0.55, 1e-12);
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kQuadratic), 0.775, 1e-12);
  EXPECT_NEAR(tolerance(x, 0, 1, margin, Sigmoid::kTanhSquared), 0.4805061467040842, 1e-12);
}

TEST(Tolerance, FiniteSupportSigmoidsReachZero) {
  // c * d >= 1 at two margins for v = 0.1 (c = 0.795, 0.9, 0.949).
  EXPECT_EQ(tolerance(3.0, 0, 1, 1.0, Sigmoid::kCosine), 0.0);
  EXPECT_EQ(tolerance(3.0, 0, 1, 1.0, Sigmoid::kLinear), 0.0);
  EXPECT_EQ(tolerance(3.0, 0, 1, 1.0, Sigmoid::kQuadratic), 0.0);
  EXPECT_NEAR(tolerance(3.0, 0, 1, 1.0, Sigmoid::kGaussian), 1e-4, 1e-15);
}

TEST(Tolerance, ZeroValueAtMarginForQuadratic) {
  // Cartpole's small_control: quadratic, margin 1, v = 0: 1 - u^2.
  EXPECT_NEAR(tolerance(0.5, 0, 0, 1.0, Sigmoid::kQuadratic, 0.0), 0.75, 1e-12);
  EXPECT_EQ(tolerance(1.0, 0, 0, 1.0, Sigmoid::kQuadratic, 0.0), 0.0);
}

TEST(Tolerance, HardIndicatorWithoutMargin) {
  EXPECT_EQ(tolerance(1.01, 0, 1), 0.0);
  EXPECT_EQ(tolerance(0.99, 0, 1), 1.0);
}

TEST(Tolerance, InfiniteUpperBound) {
  EXPECT_EQ(tolerance(5.0, 1.2, INFINITY, 0.6), 1.0);
  EXPECT_NEAR(tolerance(0.6, 1.2, INFINITY, 0.6), 0.1, 1e-12);
}

TEST(Tolerance, MonotoneOutsideBounds) {
  for (Sigmoid s : kAll) {
    double previous = 1.0;
    for (double x = 1.0; x < 3.0; x += 0.05) {
      const double value = tolerance(x, 0, 1, 1.0, s);
      EXPECT_LE(value, previous + 1e-15);
      previous = value;
    }
  }
}

TEST(Tolerance, RejectsBadArguments) {
  EXPECT_THROW(tolerance(0, 1, 0), std::invalid_argument);
  EXPECT_THROW(tolerance(0, 0, 1, -1.0), std::invalid_argument);
  EXPECT_THROW(tolerance(2, 0, 1, 1.0, Sigmoid::kGaussian, 0.0), std::invalid_argument);
  EXPECT_THROW(tolerance(2, 0, 1, 1.0, Sigmoid::kLinear, 1.0), std::invalid_argument);
}

}  // namespace

namespace rltsc_sim {
namespace {

TEST(Statistics, PercentileIsTheNearestRankOfTheSortedValues) {
  EXPECT_EQ(percentile({}, 0.5), 0.0);
  EXPECT_EQ(percentile({5, 1, 3}, 0.5), 3.0);     // odd count: the middle
  EXPECT_EQ(percentile({4, 1, 3, 2}, 0.5), 3.0);  // even count: the upper middle
  EXPECT_EQ(percentile({4, 1, 3, 2}, 0.0), 1.0);
  EXPECT_EQ(percentile({4, 1, 3, 2}, 1.0), 4.0);
  std::vector<double> hundred;
  for (int i = 100; i >= 1; --i) hundred.push_back(i);
  EXPECT_EQ(percentile(hundred, 0.99), 99.0);  // rank round(0.99 * 99) = 98
}

}  // namespace
}  // namespace rltsc_sim
