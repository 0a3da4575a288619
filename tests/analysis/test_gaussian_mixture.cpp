// One- and two-Gaussian maximum-likelihood fits recover the parameters of synthetic samples
// drawn from a known law; the information criterion picks the right number of peaks, also
// for correlated samples; the peak errors follow the correlation of the series.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/random.hpp"
#include "stats/block_average.hpp"
#include "stats/gaussian_mixture.hpp"

using namespace grains;

namespace {

double normal(Random& rng) {
  double u = rng.uniform();
  while (u <= 0) u = rng.uniform();
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * 3.14159265358979323846 * rng.uniform());
}

std::vector<double> gaussian_sample(std::size_t n, double mean, double sigma, std::uint64_t seed) {
  Random rng(seed);
  std::vector<double> x(n);
  for (double& v : x) v = mean + sigma * normal(rng);
  return x;
}

std::vector<double> mixture_sample(std::size_t n, double w2, double m1, double s1, double m2, double s2,
                                   std::uint64_t seed) {
  Random rng(seed);
  std::vector<double> x(n);
  for (double& v : x) v = rng.uniform() < w2 ? m2 + s2 * normal(rng) : m1 + s1 * normal(rng);
  return x;
}

// Stationary AR(1) with unit variance: statistical inefficiency (1 + rho) / (1 - rho).
std::vector<double> ar1(std::size_t n, double rho, double mean, double sigma, std::uint64_t seed) {
  Random rng(seed);
  std::vector<double> x(n);
  double y = normal(rng);
  const double s = std::sqrt(1 - rho * rho);
  for (double& v : x) {
    y = rho * y + s * normal(rng);
    v = mean + sigma * y;
  }
  return x;
}

// A bistable signal: a two-state telegraph process (mean dwell `dwell` samples) plus AR(1) noise.
std::vector<double> telegraph(std::size_t n, double lo, double hi, double noise, double dwell, std::uint64_t seed) {
  Random rng(seed);
  std::vector<double> x(n);
  bool up = false;
  double y = 0;
  for (double& v : x) {
    if (rng.uniform() < 1.0 / dwell) up = !up;
    y = 0.8 * y + 0.6 * normal(rng);
    v = (up ? hi : lo) + noise * y;
  }
  return x;
}

}  // namespace

TEST(GaussianMixture, OneGaussianFitIsTheSampleMeanAndSpread) {
  const std::vector<double> x = gaussian_sample(4000, 0.3, 0.05, 11);
  const MixtureFit f = fit_one_gaussian(x);
  ASSERT_EQ(f.components.size(), 1u);
  EXPECT_NEAR(f.components[0].mean, 0.3, 4 * 0.05 / std::sqrt(4000.0));
  EXPECT_NEAR(f.components[0].sigma, 0.05, 4 * 0.05 / std::sqrt(2 * 4000.0));
  EXPECT_EQ(f.parameters(), 2);
  // The log-likelihood of the ML Gaussian: -n/2 (1 + ln(2 pi sigma^2)).
  const double s = f.components[0].sigma;
  EXPECT_NEAR(f.log_likelihood, -0.5 * 4000 * (1 + std::log(2 * 3.14159265358979323846 * s * s)), 1e-6);
}

TEST(GaussianMixture, TwoGaussiansRecoverAKnownMixture) {
  const double w2 = 0.65, m1 = 1.0, s1 = 0.1, m2 = 1.6, s2 = 0.15;
  const std::vector<double> x = mixture_sample(6000, w2, m1, s1, m2, s2, 5);
  const MixtureFit f = fit_two_gaussians(x);
  ASSERT_EQ(f.components.size(), 2u);
  EXPECT_TRUE(f.converged);
  EXPECT_EQ(f.parameters(), 5);
  EXPECT_NEAR(f.components[0].weight, 1 - w2, 0.03);
  EXPECT_NEAR(f.components[0].mean, m1, 0.015);
  EXPECT_NEAR(f.components[0].sigma, s1, 0.012);
  EXPECT_NEAR(f.components[1].mean, m2, 0.015);
  EXPECT_NEAR(f.components[1].sigma, s2, 0.012);
  // The maxima of the fitted density sit near those of the true density (not exactly at the means).
  MixtureFit truth;
  truth.components = {{1 - w2, m1, s1}, {w2, m2, s2}};
  const std::vector<double> tp = truth.peaks(), fp = f.peaks();
  ASSERT_EQ(tp.size(), 2u);
  ASSERT_EQ(fp.size(), 2u);
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(fp[k], tp[k], 0.02);
  // The two-component fit is better than one by far.
  EXPECT_GT(f.log_likelihood, fit_one_gaussian(x).log_likelihood + 500);
}

TEST(GaussianMixture, PeaksOfACloseMixtureAreOne) {
  MixtureFit f;
  f.components = {{0.5, 0.0, 1.0}, {0.5, 1.5, 1.0}};  // separation < 2 sigma: unimodal
  const std::vector<double> p = f.peaks();
  ASSERT_EQ(p.size(), 1u);
  EXPECT_NEAR(p[0], 0.75, 1e-9);
  f.components = {{0.5, 0.0, 1.0}, {0.5, 3.0, 1.0}};
  EXPECT_EQ(f.peaks().size(), 2u);
}

TEST(GaussianMixture, CriterionPicksTheRightNumberOfPeaks) {
  PeakOptions fast;
  fast.bootstrap = 40;  // the peak errors are tested elsewhere
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const PeakAnalysis one = analyse_peaks(gaussian_sample(2000, 5.0, 0.4, seed), fast);
    EXPECT_EQ(one.chosen_components, 1) << "seed " << seed << " delta " << one.criterion_one - one.criterion_two;
    ASSERT_EQ(one.peaks.size(), 1u);
    EXPECT_NEAR(one.peaks[0], 5.0, 4 * one.peak_stderr[0]);
    const PeakAnalysis two = analyse_peaks(mixture_sample(2000, 0.4, 4.0, 0.25, 5.0, 0.25, 100 + seed), fast);
    EXPECT_EQ(two.chosen_components, 2) << "seed " << seed;
    ASSERT_EQ(two.peaks.size(), 2u);
    EXPECT_TRUE(two.bistable());
    EXPECT_NEAR(two.peaks[0], 4.0, 0.05);
    EXPECT_NEAR(two.peaks[1], 5.0, 0.05);
  }
  // AIC penalises less: still one Gaussian for a clean Gaussian sample of this size, two for the mixture.
  PeakOptions aic = fast;
  aic.criterion = InformationCriterion::Aic;
  EXPECT_EQ(analyse_peaks(mixture_sample(2000, 0.4, 4.0, 0.25, 5.0, 0.25, 7), aic).chosen_components, 2);
  EXPECT_EQ(parse_criterion("aic"), InformationCriterion::Aic);
  EXPECT_THROW(parse_criterion("dic"), std::invalid_argument);
}

TEST(GaussianMixture, CorrelatedSamplesDoNotFakeASecondPeak) {
  // A strongly correlated Gaussian series (g ~ 39) wanders: counted as independent samples its
  // histogram is lumpy enough for BIC to take two components in some realisations; with the
  // inefficiency accounted for, never.
  int fooled = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const std::vector<double> x = ar1(5000, 0.95, 0.0, 1.0, seed);
    const PeakAnalysis a = analyse_peaks(x);
    EXPECT_EQ(a.chosen_components, 1) << "seed " << seed;
    EXPECT_GT(a.inefficiency, 15);
    PeakOptions naive;
    naive.inefficiency = 1.0;
    naive.bootstrap = 0;  // only the choice matters here
    fooled += analyse_peaks(x, naive).chosen_components == 2;
    // The error of the single peak is the error of a correlated mean: sigma sqrt(g / n), g = 39.
    const double truth = std::sqrt(39.0 / 5000.0);
    EXPECT_GT(a.peak_stderr[0], truth / 1.7) << "seed " << seed;
    EXPECT_LT(a.peak_stderr[0], truth * 1.7) << "seed " << seed;
  }
  EXPECT_GT(fooled, 0) << "the naive criterion should be fooled at least once (else this test shows nothing)";
}

TEST(GaussianMixture, BistableSignalGivesTwoStationaryValuesWithHonestErrors) {
  const double lo = 2e-4, hi = 6e-4, noise = 6e-5;
  int covered = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const std::vector<double> x = telegraph(3000, lo, hi, noise, 120, seed);
    PeakOptions o;
    o.seed = seed;
    const PeakAnalysis a = analyse_peaks(x, o);
    ASSERT_EQ(a.chosen_components, 2) << "seed " << seed;
    ASSERT_EQ(a.peaks.size(), 2u);
    EXPECT_GT(a.bimodal_fraction, 0.9);
    EXPECT_GE(a.bootstrap_block, 10);  // blocks follow the switching, not single samples
    for (int k = 0; k < 2; ++k) {
      ASSERT_TRUE(std::isfinite(a.peak_stderr[k]));
      EXPECT_GT(a.peak_stderr[k], 0);
      EXPECT_LT(a.peak_stderr[k], 0.2 * (hi - lo));
    }
    covered += std::fabs(a.peaks[0] - lo) < 3 * a.peak_stderr[0] && std::fabs(a.peaks[1] - hi) < 3 * a.peak_stderr[1];
  }
  EXPECT_GE(covered, 5) << "3-sigma intervals of the peaks should contain the true levels";
}

TEST(GaussianMixture, RefusesTooFewOrConstantSamples) {
  EXPECT_THROW(analyse_peaks(std::vector<double>(5, 1.0)), std::invalid_argument);
  EXPECT_THROW(analyse_peaks(std::vector<double>(100, 1.0)), std::invalid_argument);
  EXPECT_THROW(fit_two_gaussians(std::vector<double>(100, 2.0)), std::invalid_argument);
}

TEST(GaussianMixture, HistogramCountsAndDensity) {
  const std::vector<double> x = gaussian_sample(1000, 0, 1, 3);
  const Histogram h = make_histogram(x);
  ASSERT_EQ(h.edges.size(), h.counts.size() + 1);
  long total = 0;
  double integral = 0;
  for (std::size_t k = 0; k < h.counts.size(); ++k) {
    total += h.counts[k];
    integral += h.density[k] * (h.edges[k + 1] - h.edges[k]);
  }
  EXPECT_EQ(total, 1000);
  EXPECT_NEAR(integral, 1.0, 1e-12);
  EXPECT_GE(h.counts.size(), 10u);
  EXPECT_EQ(make_histogram(x, 7).counts.size(), 7u);
}

// Two narrow peaks three decades apart, as log10 Sigma_xy of a bistable run is: the chosen bins
// resolve each peak (a Freedman-Diaconis width, 2 IQR / n^(1/3) ~ 0.6 here, is clamped to 10
// bins of 0.36, which put the low peak in about 3 bins), and the histogram's mean and variance
// follow the sample's to within the binning (Sheppard: w^2 / 12 in the variance).
TEST(GaussianMixture, HistogramResolvesTwoNarrowPeaksFarApart) {
  std::vector<double> x = gaussian_sample(600, -6.0, 0.15, 5);
  const std::vector<double> b = gaussian_sample(400, -3.2, 0.1, 6);
  x.insert(x.end(), b.begin(), b.end());
  const Histogram h = make_histogram(x);
  std::vector<double> s = x;
  std::sort(s.begin(), s.end());
  const double fd = 2 * (s[749] - s[249]) / std::cbrt(1000.0);
  ASSERT_GT(fd, 0.3);  // the Freedman-Diaconis width here: wider than either peak
  double sample_mean = 0, sample_second = 0;
  for (double v : x) {
    sample_mean += v / 1000.0;
    sample_second += v * v / 1000.0;
  }
  const double sample_var = sample_second - sample_mean * sample_mean;
  int in_low = 0, in_high = 0;
  double mean = 0, second = 0;
  for (std::size_t k = 0; k < h.counts.size(); ++k) {
    const double c = 0.5 * (h.edges[k] + h.edges[k + 1]);
    if (h.counts[k] >= 10) ++(c < -4.6 ? in_low : in_high);
    mean += h.counts[k] * c / 1000.0;
    second += h.counts[k] * c * c / 1000.0;
  }
  EXPECT_GE(in_low, 4);
  EXPECT_GE(in_high, 3);
  const double width = h.edges[1] - h.edges[0];
  EXPECT_LT(width, 0.1);
  EXPECT_NEAR(mean, sample_mean, width / 2);
  EXPECT_NEAR(second - mean * mean, sample_var + width * width / 12, 0.01 * sample_var);
}
