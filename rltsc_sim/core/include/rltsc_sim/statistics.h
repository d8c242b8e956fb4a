#pragma once

#include <cmath>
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

}  // namespace rltsc_sim
