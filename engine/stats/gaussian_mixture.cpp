#include "stats/gaussian_mixture.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "core/random.hpp"
#include "stats/block_average.hpp"

namespace grains {

namespace {

constexpr double kLogSqrt2Pi = 0.91893853320467274178;  // ln sqrt(2 pi)

double log_normal(double x, double mean, double sigma) {
  const double u = (x - mean) / sigma;
  return -0.5 * u * u - std::log(sigma) - kLogSqrt2Pi;
}

void sort_components(MixtureFit& f) {
  std::sort(f.components.begin(), f.components.end(),
            [](const GaussianComponent& a, const GaussianComponent& b) { return a.mean < b.mean; });
}

struct Moments {
  double mean = 0, sd = 0;
};
Moments moments(const std::vector<double>& x) {
  Moments m;
  for (double v : x) m.mean += v;
  m.mean /= static_cast<double>(x.size());
  double ss = 0;
  for (double v : x) ss += (v - m.mean) * (v - m.mean);
  m.sd = std::sqrt(ss / static_cast<double>(x.size()));
  return m;
}

double mixture_log_likelihood(const std::vector<double>& x, const std::vector<GaussianComponent>& c) {
  double ll = 0;
  for (double v : x) {
    double hi = -INFINITY;
    double lp[2];
    for (std::size_t k = 0; k < c.size(); ++k) {
      lp[k] = std::log(c[k].weight) + log_normal(v, c[k].mean, c[k].sigma);
      hi = std::max(hi, lp[k]);
    }
    double s = 0;
    for (std::size_t k = 0; k < c.size(); ++k) s += std::exp(lp[k] - hi);
    ll += hi + std::log(s);
  }
  return ll;
}

// EM for two components; sigma_floor keeps both components proper. Converged when the
// log-likelihood changes by less than 1e-9 (relative) per iteration.
MixtureFit em_two(const std::vector<double>& x, std::vector<GaussianComponent> c, double sigma_floor,
                  int max_iterations = 1000) {
  const std::size_t n = x.size();
  std::vector<double> r(n);  // responsibility of component 1
  MixtureFit f;
  f.samples = static_cast<long>(n);
  double previous = -INFINITY;
  f.converged = false;
  for (int it = 1; it <= max_iterations; ++it) {
    // E step (and the log-likelihood of the current parameters), one exp and one log per sample.
    const double a0 = std::log(c[0].weight) - std::log(c[0].sigma) - kLogSqrt2Pi, h0 = 0.5 / (c[0].sigma * c[0].sigma);
    const double a1 = std::log(c[1].weight) - std::log(c[1].sigma) - kLogSqrt2Pi, h1 = 0.5 / (c[1].sigma * c[1].sigma);
    double ll = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double u0 = x[i] - c[0].mean, u1 = x[i] - c[1].mean;
      const double l0 = a0 - h0 * u0 * u0, l1 = a1 - h1 * u1 * u1;
      if (l1 >= l0) {
        const double e = std::exp(l0 - l1);
        ll += l1 + std::log1p(e);
        r[i] = 1.0 / (1.0 + e);
      } else {
        const double e = std::exp(l1 - l0);
        ll += l0 + std::log1p(e);
        r[i] = e / (1.0 + e);
      }
    }
    f.iterations = it;
    f.log_likelihood = ll;
    if (std::fabs(ll - previous) <= 1e-9 * std::max(1.0, std::fabs(ll))) {
      f.converged = true;
      break;
    }
    previous = ll;
    // M step.
    double w1 = 0, m0 = 0, m1 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      w1 += r[i];
      m0 += (1 - r[i]) * x[i];
      m1 += r[i] * x[i];
    }
    const double w0 = static_cast<double>(n) - w1;
    if (w0 < 1e-9 * n || w1 < 1e-9 * n) break;  // one component emptied: a degenerate fit
    m0 /= w0;
    m1 /= w1;
    double v0 = 0, v1 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      v0 += (1 - r[i]) * (x[i] - m0) * (x[i] - m0);
      v1 += r[i] * (x[i] - m1) * (x[i] - m1);
    }
    c[0] = {w0 / n, m0, std::max(sigma_floor, std::sqrt(v0 / w0))};
    c[1] = {w1 / n, m1, std::max(sigma_floor, std::sqrt(v1 / w1))};
  }
  f.components = c;
  f.log_likelihood = mixture_log_likelihood(x, c);
  sort_components(f);
  return f;
}

}  // namespace

double MixtureFit::density(double x) const {
  double p = 0;
  for (const GaussianComponent& c : components) p += c.weight * std::exp(log_normal(x, c.mean, c.sigma));
  return p;
}

std::vector<double> MixtureFit::peaks() const {
  if (components.empty()) return {};
  if (components.size() == 1) return {components[0].mean};
  // Every maximum lies between the outer means: scan the sign of the density's derivative
  // there and bisect each change from + to - (the derivative is accurate where the density is flat).
  auto slope = [&](double x) {
    double d = 0;
    for (const GaussianComponent& c : components)
      d += -c.weight * std::exp(log_normal(x, c.mean, c.sigma)) * (x - c.mean) / (c.sigma * c.sigma);
    return d;
  };
  double lo = INFINITY, hi = -INFINITY, step = INFINITY;
  for (const GaussianComponent& c : components) {
    lo = std::min(lo, c.mean);
    hi = std::max(hi, c.mean);
    step = std::min(step, c.sigma);
  }
  if (!(hi > lo)) return {lo};
  const int m = std::max(400, static_cast<int>(std::min(20000.0, 20.0 * (hi - lo) / step)));
  const double h = (hi - lo) / m;
  std::vector<double> out;
  // Just outside the outer means the slope points inwards, so the scan brackets every maximum.
  double xa = lo - 0.5 * h, da = slope(xa);
  for (int k = 0; k <= m; ++k) {
    const double xb = k == m ? hi + 0.5 * h : lo + (k + 0.5) * h, db = slope(xb);
    if (da > 0 && db <= 0) {
      double a = xa, b = xb;
      for (int it = 0; it < 200 && b - a > 4 * std::numeric_limits<double>::epsilon() * std::max(std::fabs(a), std::fabs(b));
           ++it) {
        const double mid = 0.5 * (a + b);
        (slope(mid) > 0 ? a : b) = mid;
      }
      out.push_back(0.5 * (a + b));
    }
    xa = xb;
    da = db;
  }
  if (out.empty()) out.push_back(density(lo) >= density(hi) ? lo : hi);
  return out;
}

MixtureFit fit_one_gaussian(const std::vector<double>& x) {
  if (x.empty()) throw std::invalid_argument("fit_one_gaussian: no samples");
  const Moments m = moments(x);
  MixtureFit f;
  f.samples = static_cast<long>(x.size());
  f.components = {{1.0, m.mean, m.sd}};
  f.log_likelihood = m.sd > 0 ? mixture_log_likelihood(x, f.components) : INFINITY;
  f.iterations = 0;
  return f;
}

MixtureFit fit_two_gaussians_from(const std::vector<double>& x, const MixtureFit& start) {
  if (start.components.size() != 2) throw std::invalid_argument("fit_two_gaussians_from: start needs two components");
  const double floor = std::max(1e-300, 1e-3 * moments(x).sd);
  std::vector<GaussianComponent> c = start.components;
  for (GaussianComponent& k : c) {
    k.sigma = std::max(k.sigma, floor);
    k.weight = std::clamp(k.weight, 1e-6, 1 - 1e-6);
  }
  // Started from a nearby fit (bootstrap resamples): a bounded number of iterations.
  return em_two(x, c, floor, 300);
}

MixtureFit fit_two_gaussians(const std::vector<double>& x) {
  if (x.size() < 5) throw std::invalid_argument("fit_two_gaussians: needs at least 5 samples");
  const Moments m = moments(x);
  if (!(m.sd > 0)) throw std::invalid_argument("fit_two_gaussians: the samples are all equal");
  const double floor = 1e-3 * m.sd;
  std::vector<double> sorted = x;
  std::sort(sorted.begin(), sorted.end());
  MixtureFit best;
  best.log_likelihood = -INFINITY;
  // Starts: split the sorted sample at several quantiles; each side's mean and spread.
  for (double q : {0.5, 0.3, 0.7, 0.15, 0.85}) {
    const std::size_t cut = std::clamp<std::size_t>(static_cast<std::size_t>(q * sorted.size()), 2, sorted.size() - 2);
    const std::vector<double> a(sorted.begin(), sorted.begin() + cut), b(sorted.begin() + cut, sorted.end());
    const Moments ma = moments(a), mb = moments(b);
    std::vector<GaussianComponent> c = {{q, ma.mean, std::max(floor, ma.sd)}, {1 - q, mb.mean, std::max(floor, mb.sd)}};
    MixtureFit f = em_two(x, c, floor);
    if (f.log_likelihood > best.log_likelihood) best = f;
  }
  return best;
}

InformationCriterion parse_criterion(const std::string& name) {
  if (name == "bic") return InformationCriterion::Bic;
  if (name == "aic") return InformationCriterion::Aic;
  throw std::invalid_argument("unknown information criterion '" + name + "'; allowed: bic, aic");
}

const char* criterion_name(InformationCriterion c) { return c == InformationCriterion::Bic ? "bic" : "aic"; }

double information_criterion(const MixtureFit& f, InformationCriterion c, double g) {
  g = std::max(1.0, g);
  const double k = f.parameters();
  const double n_eff = std::max(1.0, f.samples / g);
  const double fit = -2.0 * f.log_likelihood / g;
  return fit + (c == InformationCriterion::Bic ? k * std::log(n_eff) : 2.0 * k);
}

PeakAnalysis analyse_peaks(const std::vector<double>& x, const PeakOptions& o) {
  if (x.size() < 10) throw std::invalid_argument("analyse_peaks: needs at least 10 samples, got " + std::to_string(x.size()));
  PeakAnalysis a;
  a.criterion = o.criterion;
  const BlockEstimate be = block_average(x);
  if (!(be.levels.size() > 0 && be.levels.front().stderr_ > 0))
    throw std::invalid_argument("analyse_peaks: the samples are all equal");
  a.inefficiency = o.inefficiency > 0 ? std::max(1.0, o.inefficiency) : be.inefficiency;
  a.effective_samples = x.size() / a.inefficiency;
  a.one = fit_one_gaussian(x);
  a.two = fit_two_gaussians(x);
  a.criterion_one = information_criterion(a.one, o.criterion, a.inefficiency);
  a.criterion_two = information_criterion(a.two, o.criterion, a.inefficiency);
  a.chosen_components = a.criterion_two < a.criterion_one ? 2 : 1;
  a.peaks = a.chosen().peaks();
  if (a.peaks.size() == 1) {
    // One stationary value: the maximum of a single Gaussian is the mean (block-averaged error);
    // a unimodal two-component fit's maximum gets the bootstrap below.
    if (a.chosen_components == 1) {
      a.peak_stderr = {be.stderr_ * (o.inefficiency > 0 ? std::sqrt(a.inefficiency / be.inefficiency) : 1.0)};
      return a;
    }
  }
  // Moving-block bootstrap: blocks of about g samples (at least the block-averaging plateau),
  // at least 10 blocks.
  const std::size_t n = x.size();
  std::size_t block = static_cast<std::size_t>(std::ceil(std::max<double>(a.inefficiency, be.block_size)));
  block = std::clamp<std::size_t>(block, 1, std::max<std::size_t>(1, n / 10));
  a.bootstrap_block = static_cast<long>(block);
  Random rng(o.seed);
  const std::size_t nblocks = (n + block - 1) / block;
  std::vector<std::vector<double>> positions(a.peaks.size());
  int bimodal = 0;
  std::vector<double> resample;
  resample.reserve(nblocks * block);
  for (int b = 0; b < o.bootstrap; ++b) {
    resample.clear();
    for (std::size_t k = 0; k < nblocks; ++k) {
      const std::size_t start = static_cast<std::size_t>(rng.uniform() * (n - block + 1));
      resample.insert(resample.end(), x.begin() + start, x.begin() + start + block);
    }
    resample.resize(n);
    const MixtureFit f = fit_two_gaussians_from(resample, a.two);
    const std::vector<double> p = f.peaks();
    if (p.size() == 2) ++bimodal;
    // Each bootstrap maximum is attributed to the nearest full-data peak.
    std::vector<bool> used(a.peaks.size(), false);
    for (double v : p) {
      std::size_t best = 0;
      for (std::size_t k = 1; k < a.peaks.size(); ++k)
        if (std::fabs(v - a.peaks[k]) < std::fabs(v - a.peaks[best])) best = k;
      if (!used[best]) {
        positions[best].push_back(v);
        used[best] = true;
      }
    }
  }
  a.bootstrap_samples = o.bootstrap;
  a.bimodal_fraction = o.bootstrap > 0 ? static_cast<double>(bimodal) / o.bootstrap : 0.0;
  for (const std::vector<double>& v : positions) {
    if (v.size() < 2) {
      a.peak_stderr.push_back(NAN);
      continue;
    }
    const Moments m = moments(v);
    a.peak_stderr.push_back(m.sd * std::sqrt(v.size() / (v.size() - 1.0)));
  }
  return a;
}

namespace {
// Shimazaki and Shinomoto (Neural Comput. 19, 1503, 2007): the bin count whose histogram
// minimises the estimated mean integrated squared error against the underlying density, cost
// (2 k - v) / w^2 for mean count k and (biased) count variance v at width w. Unlike
// Freedman-Diaconis, whose width scales with the interquartile range, it does not merge two
// narrow peaks far apart into a few wide bins. s: sorted samples, hi > lo.
int optimal_bin_count(const std::vector<double>& s, double lo, double hi, int min_bins, int max_bins) {
  int best = min_bins;
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<long> counts;
  for (int n = min_bins; n <= max_bins; ++n) {
    const double w = (hi - lo) / n;
    counts.assign(n, 0);
    for (double v : s) ++counts[std::clamp(static_cast<int>((v - lo) / w), 0, n - 1)];
    double mean = 0, var = 0;
    for (long c : counts) mean += c;
    mean /= n;
    for (long c : counts) var += (c - mean) * (c - mean);
    var /= n;
    const double cost = (2 * mean - var) / (w * w);
    if (cost < best_cost) {
      best_cost = cost;
      best = n;
    }
  }
  return best;
}
}  // namespace

Histogram make_histogram(const std::vector<double>& x, int bins) {
  if (x.empty()) throw std::invalid_argument("make_histogram: no samples");
  std::vector<double> s = x;
  std::sort(s.begin(), s.end());
  const double lo = s.front(), hi = s.back();
  if (bins <= 0) bins = hi > lo ? optimal_bin_count(s, lo, hi, 10, 100) : 10;
  Histogram h;
  const double span = hi > lo ? hi - lo : std::max(1e-300, std::fabs(lo) * 1e-9 + 1e-300);
  const double w = span / bins;
  for (int k = 0; k <= bins; ++k) h.edges.push_back(lo + k * w);
  h.counts.assign(bins, 0);
  for (double v : x) {
    int k = static_cast<int>((v - lo) / w);
    ++h.counts[std::clamp(k, 0, bins - 1)];
  }
  for (long c : h.counts) h.density.push_back(c / (x.size() * w));
  return h;
}

}  // namespace grains
