#pragma once
// Drift test for a steady-state window: least-squares slope of the series against its sample
// index, fitted to block means (block length from the block-averaging analysis of the series
// less its straight-line fit) so that correlated fluctuations are not mistaken for a trend. The slope's t statistic has nb - 2
// degrees of freedom for nb blocks; a series is flagged as drifting when its two-sided p-value
// (Student's t) is below kDriftFalseAlarm and the implied change over the window exceeds twice
// the standard error of the mean. A fixed threshold on t instead (|t| > 3) flagged 0.5-5 % of
// stationary AR(1) series of 1000 samples, more the more correlated (fewer blocks); this flags
// 0.15-0.35 % of them up to an inefficiency of 40, 0.8 % at 100 (tests/test_statistics.cpp,
// Trend.*).
#include <vector>

#include "stats/block_average.hpp"

namespace grains {

// The false-alarm probability per series (a stationary series is flagged this often): that of a
// 3-sigma Gaussian excursion, so that with many blocks the rule is the old |t| > 3, and with
// few it asks for the larger t their few degrees of freedom need.
inline constexpr double kDriftFalseAlarm = 0.0027;

struct Trend {
  double slope = 0;         // per sample
  double slope_stderr = 0;  // per sample
  double t = 0;             // slope / stderr
  long blocks = 0;          // block means fitted (t has blocks - 2 degrees of freedom)
  double p_value = 1;       // two-sided, Student's t with blocks - 2 degrees of freedom
  double change = 0;        // slope * window length
  bool drifting = false;
};

// `blocks`: the block analysis of x itself, whose standard error the change is compared with.
Trend trend_test(const std::vector<double>& x, const BlockEstimate& blocks);

// P(|T| >= |t|) for Student's t with `dof` degrees of freedom (dof > 0).
double student_t_two_sided_p(double t, double dof);

}  // namespace grains
