#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace rltsc_sim {

struct MeanStd {
  double mean = 0;
  double std = 0;  ///< population standard deviation (the control suite's convention)
};

/// Mean and population standard deviation; zeros for no values.
inline MeanStd mean_and_std(const std::vector<double>& values) {
  MeanStd out;
  if (values.empty()) return out;
  for (double v : values) out.mean += v / values.size();
  for (double v : values) out.std += (v - out.mean) * (v - out.mean) / values.size();
  out.std = std::sqrt(out.std);
  return out;
}

/// The value at fraction p (0..1) of the sorted values, nearest rank
/// (p = 0.5: the median, the upper one for an even count); 0 for no values.
inline double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(p * (values.size() - 1) + 0.5);
  return values[std::min(values.size() - 1, rank)];
}

}  // namespace rltsc_sim
