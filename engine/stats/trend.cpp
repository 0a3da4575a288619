#include "stats/trend.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

Trend trend_test(const std::vector<double>& x, const BlockEstimate& e) {
  Trend t;
  const long n = static_cast<long>(x.size());
  const long b = std::max<long>(1, e.block_size);
  const long nb = n / b;
  if (nb < 4) return t;
  // Regress block means on block centres.
  std::vector<double> xm(nb), tm(nb);
  for (long k = 0; k < nb; ++k) {
    double s = 0;
    for (long q = 0; q < b; ++q) s += x[k * b + q];
    xm[k] = s / b;
    tm[k] = (k + 0.5) * b;
  }
  double mt = 0, mx = 0;
  for (long k = 0; k < nb; ++k) {
    mt += tm[k];
    mx += xm[k];
  }
  mt /= nb;
  mx /= nb;
  double stt = 0, stx = 0;
  for (long k = 0; k < nb; ++k) {
    stt += (tm[k] - mt) * (tm[k] - mt);
    stx += (tm[k] - mt) * (xm[k] - mx);
  }
  t.slope = stx / stt;
  double rss = 0;
  for (long k = 0; k < nb; ++k) {
    const double r = xm[k] - mx - t.slope * (tm[k] - mt);
    rss += r * r;
  }
  t.slope_stderr = std::sqrt(rss / (nb - 2) / stt);
  t.t = t.slope_stderr > 0 ? t.slope / t.slope_stderr : 0.0;
  t.change = t.slope * n;
  t.drifting = std::fabs(t.t) > 3.0 && std::fabs(t.change) > 2.0 * e.stderr_;
  return t;
}

}  // namespace grains
