// Block averaging and the drift test on synthetic series of known statistics.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "stats/block_average.hpp"
#include "stats/trend.hpp"

using namespace grains;

namespace {
// AR(1): x_t = rho x_{t-1} + eps_t, Var(eps) = 1. Var(mean of n) -> (1/n) (1+rho)/(1-rho) / (1-rho^2).
std::vector<double> ar1(std::size_t n, double rho, unsigned seed, double mean = 0) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> eps(0.0, 1.0);
  std::vector<double> x(n);
  double v = eps(g) / std::sqrt(1 - rho * rho);
  for (std::size_t t = 0; t < n; ++t) {
    v = rho * v + eps(g);
    x[t] = mean + v;
  }
  return x;
}
}  // namespace

TEST(BlockAverage, IndependentSamplesGiveTheNaiveError) {
  const std::vector<double> x = ar1(4096, 0.0, 1, 5.0);
  const BlockEstimate e = block_average(x);
  EXPECT_NEAR(e.mean, 5.0, 4.0 / 64);
  EXPECT_NEAR(e.stderr_, 1.0 / 64, 0.2 / 64);
  EXPECT_LT(e.inefficiency, 1.6);
}

TEST(BlockAverage, CorrelatedAr1SeriesGetsTheTrueErrorOfTheMean) {
  const double rho = 0.9;
  const std::size_t n = 1 << 15;
  const double sigma_x = 1 / std::sqrt(1 - rho * rho);
  const double true_se = sigma_x * std::sqrt((1 + rho) / (1 - rho) / n);
  double sum_ratio = 0;
  const int trials = 20;
  for (int s = 0; s < trials; ++s) {
    const BlockEstimate e = block_average(ar1(n, rho, 100 + s));
    EXPECT_TRUE(e.converged);
    EXPECT_NEAR(e.stderr_ / true_se, 1.0, 0.35) << "seed " << s;
    sum_ratio += e.stderr_ / true_se;
    // Statistical inefficiency (1+rho)/(1-rho) = 19: effective samples about n/19.
    EXPECT_GT(e.inefficiency, 19.0 / 2);
    EXPECT_LT(e.inefficiency, 19.0 * 2);
  }
  EXPECT_NEAR(sum_ratio / trials, 1.0, 0.1);  // unbiased on average
}

TEST(BlockAverage, RatioErrorAccountsForCorrelationBetweenNumeratorAndDenominator) {
  // a = 0.4 b + noise, with b strongly fluctuating: mu = <a>/<b> is much better determined
  // than the errors of a and b separately suggest.
  std::mt19937_64 g(7);
  std::normal_distribution<double> n01(0, 1);
  const std::size_t n = 20000;
  std::vector<double> a(n), b(n);
  for (std::size_t k = 0; k < n; ++k) {
    b[k] = 10 + n01(g);
    a[k] = 0.4 * b[k] + 0.01 * n01(g);
  }
  const BlockEstimate r = ratio_block_average(a, b);
  EXPECT_NEAR(r.mean, 0.4, 1e-3);
  // Exact: Var(a - 0.4 b)/<b>^2/n = (0.01/10)^2/n.
  EXPECT_NEAR(r.stderr_, 0.001 / std::sqrt(double(n)), 0.25 * 0.001 / std::sqrt(double(n)));
  // Treating them as independent would overstate the error twentyfold.
  const double naive = 0.4 * std::hypot(block_average(a).stderr_ / 4.0, block_average(b).stderr_ / 10.0);
  EXPECT_GT(naive / r.stderr_, 20);
}

TEST(Trend, StationarySeriesIsNotFlaggedDriftingSeriesIs) {
  int false_alarms = 0;
  for (int s = 0; s < 20; ++s) {
    const std::vector<double> x = ar1(4000, 0.8, 300 + s);
    false_alarms += trend_test(x, block_average(x)).drifting;
    std::vector<double> y = x;
    for (std::size_t t = 0; t < y.size(); ++t) y[t] += 3.0 * t / y.size();  // drift of ~1 sigma_x
    EXPECT_TRUE(trend_test(y, block_average(y)).drifting) << "seed " << s;
  }
  EXPECT_LE(false_alarms, 1);
}

TEST(Trend, StudentTwoSidedPValuesAreTheExactAndTabulatedOnes) {
  EXPECT_NEAR(student_t_two_sided_p(1.0, 1), 0.5, 1e-12);                         // Cauchy: 1 - 2 atan(t) / pi
  EXPECT_NEAR(student_t_two_sided_p(3.0, 2), 1 - 3 / std::sqrt(11.0), 1e-12);     // dof 2: 1 - t / sqrt(2 + t^2)
  EXPECT_NEAR(student_t_two_sided_p(-3.0, 2), 1 - 3 / std::sqrt(11.0), 1e-12);
  EXPECT_NEAR(student_t_two_sided_p(2.447, 6), 0.05, 2e-4);                      // t tables: t_0.975
  EXPECT_NEAR(student_t_two_sided_p(3.707, 6), 0.01, 2e-5);                      // t_0.995
  EXPECT_NEAR(student_t_two_sided_p(2.228, 10), 0.05, 2e-4);
  EXPECT_NEAR(student_t_two_sided_p(1.959964, 1e7), 0.05, 1e-6);                 // the normal limit
  EXPECT_NEAR(student_t_two_sided_p(3.0, 1e7), 0.0027, 1e-5);
  EXPECT_EQ(student_t_two_sided_p(0.0, 5), 1.0);
}

TEST(Trend, AStationarySeriesIsFlaggedAtTheSameRareRateHoweverCorrelated) {
  // 1000 samples, as a run's measured window (10 strain, every 0.01): the more correlated the
  // series, the fewer the blocks the slope is fitted to, and the larger |t| must be. A fixed
  // |t| > 3 flags 0.5 % of uncorrelated series and 3.4 % at an inefficiency of 40.
  for (double rho : {0.0, 0.8, 0.95}) {
    int flagged = 0;
    const int trials = 3000;
    long blocks = 0;
    for (int s = 0; s < trials; ++s) {
      const std::vector<double> x = ar1(1000, rho, 5000 + s);
      const Trend t = trend_test(x, block_average(x));
      flagged += t.drifting;
      blocks += t.blocks;
    }
    EXPECT_LE(flagged, 0.006 * trials) << "rho " << rho << ": " << flagged << " of " << trials << " flagged, "
                                       << double(blocks) / trials << " blocks on average (nominal "
                                       << kDriftFalseAlarm << ")";
  }
}
