#include "stats/block_average.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

BlockEstimate block_average(const std::vector<double>& x) {
  BlockEstimate e;
  const long n = static_cast<long>(x.size());
  e.samples = n;
  if (n == 0) return e;
  double m = 0;
  for (double v : x) m += v;
  m /= n;
  e.mean = m;
  e.effective_samples = n;
  if (n < 2) return e;

  for (long b = 1; n / b >= 2; b *= 2) {
    const long nb = n / b;
    double mb = 0;
    std::vector<double> bm(nb);
    for (long k = 0; k < nb; ++k) {
      double s = 0;
      for (long t = 0; t < b; ++t) s += x[k * b + t];
      bm[k] = s / b;
      mb += bm[k];
    }
    mb /= nb;
    double ss = 0;
    for (double v : bm) ss += (v - mb) * (v - mb);
    e.levels.push_back({b, nb, std::sqrt(ss / (nb * (nb - 1.0)))});
  }
  const double se1 = e.levels.front().stderr_;
  if (se1 == 0) {
    e.converged = true;
    return e;
  }
  for (const BlockLevel& l : e.levels) {
    const double r = l.stderr_ / se1;
    if (static_cast<double>(l.block_size) * l.block_size * l.block_size > 2.0 * n * r * r * r * r && l.blocks >= 4) {
      e.stderr_ = l.stderr_;
      e.block_size = l.block_size;
      e.converged = true;
      break;
    }
  }
  if (!e.converged) {
    // Too short to see the plateau: take the largest estimate with at least 4 blocks.
    for (const BlockLevel& l : e.levels)
      if (l.blocks >= 4 && l.stderr_ >= e.stderr_) {
        e.stderr_ = l.stderr_;
        e.block_size = l.block_size;
      }
    if (e.stderr_ == 0) e.stderr_ = e.levels.front().stderr_;
  }
  e.inefficiency = std::max(1.0, (e.stderr_ / se1) * (e.stderr_ / se1));
  e.effective_samples = n / e.inefficiency;
  return e;
}

BlockEstimate ratio_block_average(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  double ma = 0, mb = 0;
  for (std::size_t k = 0; k < n; ++k) {
    ma += a[k];
    mb += b[k];
  }
  if (n == 0 || mb == 0) return BlockEstimate{};
  ma /= n;
  mb /= n;
  const double r = ma / mb;
  std::vector<double> lin(n);
  for (std::size_t k = 0; k < n; ++k) lin[k] = (a[k] - r * b[k]) / mb;
  BlockEstimate e = block_average(lin);
  e.mean = r;
  return e;
}

BlockEstimate inertial_number_block_average(const std::vector<double>& g, const std::vector<double>& syy) {
  const std::size_t n = std::min(g.size(), syy.size());
  double mg = 0, ms = 0;
  for (std::size_t k = 0; k < n; ++k) {
    mg += g[k];
    ms += syy[k];
  }
  if (n == 0 || ms <= 0) return BlockEstimate{};
  mg /= n;
  ms /= n;
  const double rs = std::sqrt(ms), value = mg / rs;
  std::vector<double> lin(n);
  for (std::size_t k = 0; k < n; ++k) lin[k] = (g[k] - mg) / rs - 0.5 * value * (syy[k] - ms) / ms;
  BlockEstimate e = block_average(lin);
  e.mean = value;
  return e;
}

}  // namespace grains
