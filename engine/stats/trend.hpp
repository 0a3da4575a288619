#pragma once
// Drift test for a steady-state window: least-squares slope of the series against its
// sample index, with the slope's standard error computed from block means (block length
// from the block-averaging analysis) so that correlated fluctuations are not mistaken for
// a trend. A series is flagged as drifting when |slope / stderr| > 3 and the implied change
// over the window exceeds twice the standard error of the mean.
#include <vector>

#include "stats/block_average.hpp"

namespace grains {

struct Trend {
  double slope = 0;         // per sample
  double slope_stderr = 0;  // per sample
  double t = 0;             // slope / stderr
  double change = 0;        // slope * window length
  bool drifting = false;
};

Trend trend_test(const std::vector<double>& x, const BlockEstimate& blocks);

}  // namespace grains
