#pragma once
// One- and two-Gaussian fits of a sampled distribution (the paper's P(Sigma_xy) and the local
// I / Sigma_xy histograms of banding runs), by maximum likelihood: closed form for one
// Gaussian, expectation-maximisation from several starts for two. The number of components
// is chosen by an information criterion (BIC by default, AIC on request) computed for
// *correlated* samples: n samples of a series with statistical inefficiency g (block
// averaging) carry the information of n/g independent ones, so the criterion uses the
// log-likelihood divided by g and n/g samples. The stationary values are the maxima of the
// chosen density (one or two); their standard errors come from the block-averaged error of
// the mean (one Gaussian) or from a moving-block bootstrap with blocks of about g samples
// (two), which keeps the correlation of the series.
#include <cstdint>
#include <string>
#include <vector>

namespace grains {

struct GaussianComponent {
  double weight = 1, mean = 0, sigma = 1;
};

struct MixtureFit {
  std::vector<GaussianComponent> components;  // sorted by mean
  double log_likelihood = 0;                  // sum over the samples
  long samples = 0;
  int iterations = 0;
  bool converged = true;
  int parameters() const { return components.empty() ? 0 : 3 * static_cast<int>(components.size()) - 1; }
  double density(double x) const;
  // Local maxima of the density, ascending (one or two for a two-component fit).
  std::vector<double> peaks() const;
};

// Maximum-likelihood single Gaussian (sigma is the ML estimate, divisor n).
MixtureFit fit_one_gaussian(const std::vector<double>& x);
// Two-component mixture by EM from several starts (splits at quantiles); the best likelihood.
// sigma is floored at 1e-3 of the sample standard deviation so a component cannot collapse.
MixtureFit fit_two_gaussians(const std::vector<double>& x);
// EM from a given start, at most 300 iterations (bootstrap refits start from the full-data fit).
MixtureFit fit_two_gaussians_from(const std::vector<double>& x, const MixtureFit& start);

enum class InformationCriterion { Bic, Aic };
InformationCriterion parse_criterion(const std::string& name);  // "bic" | "aic"
const char* criterion_name(InformationCriterion c);
// -2 lnL / g + penalty(k, n / g): the criterion for n samples with inefficiency g >= 1.
double information_criterion(const MixtureFit& f, InformationCriterion c, double inefficiency);

struct PeakAnalysis {
  MixtureFit one, two;
  InformationCriterion criterion = InformationCriterion::Bic;
  double criterion_one = 0, criterion_two = 0;  // smaller is better
  int chosen_components = 1;                    // 1 or 2
  double inefficiency = 1;                      // of the series (block averaging)
  double effective_samples = 0;
  std::vector<double> peaks;        // maxima of the chosen fit: the stationary value(s)
  std::vector<double> peak_stderr;  // one per peak
  // Two components chosen: bootstrap resamples whose refit still had two maxima.
  double bimodal_fraction = 0;
  int bootstrap_samples = 0;
  long bootstrap_block = 0;  // samples per block
  bool bistable() const { return peaks.size() == 2; }
  const MixtureFit& chosen() const { return chosen_components == 2 ? two : one; }
};

struct PeakOptions {
  InformationCriterion criterion = InformationCriterion::Bic;
  int bootstrap = 200;          // resamples for the two-peak errors
  std::uint64_t seed = 1;       // of the bootstrap: the analysis is reproducible
  double inefficiency = 0;      // > 0: use this g (e.g. of a pooled space-time series); 0: block averaging of x
};

// x: a time series in sampling order (the order matters for the correlation and the blocks).
// Throws std::invalid_argument for fewer than 10 samples or a constant series.
PeakAnalysis analyse_peaks(const std::vector<double>& x, const PeakOptions& options = {});

struct Histogram {
  std::vector<double> edges;    // bins + 1
  std::vector<long> counts;
  std::vector<double> density;  // counts / (n * width): comparable to a fitted density
};
// bins <= 0: the count of 10 ... 100 that minimises the estimated integrated squared error
// (Shimazaki-Shinomoto), which also resolves two narrow peaks far apart. The estimate takes the
// samples as independent: a display choice. For a correlated series it resolves finer than
// n / g effective samples support (at g ~ 50, the bistable runs', it would pick 10 bins); the
// fits and the choice between one and two peaks account for g (analyse_peaks).
Histogram make_histogram(const std::vector<double>& x, int bins = 0);

}  // namespace grains
