// Empirical quantiles: the manager's deadline mode (its latency quantiles) and the scenarios'
// latency percentiles. Internal to the runtime module.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace parvis::rtm::internal {

// The q-quantile (q in [0, 1]) of `values` by linear interpolation between order statistics
// (Hyndman and Fan's type 7, numpy.percentile's default), so a figure can be checked against
// numpy on a trace. Reorders `values`; 0 for none.
inline double EmpiricalQuantile(std::vector<double>& values, double q) {
  if (values.empty()) return 0;
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  std::nth_element(values.begin(), values.begin() + lo, values.end());
  const double v_lo = values[lo];
  if (lo + 1 >= values.size()) return v_lo;
  const double v_hi = *std::min_element(values.begin() + lo + 1, values.end());
  return v_lo + (pos - static_cast<double>(lo)) * (v_hi - v_lo);
}

}  // namespace parvis::rtm::internal
