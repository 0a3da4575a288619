#include "stats/trend.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

namespace {
// Continued fraction of the regularised incomplete beta function I_x(a, b) (modified Lentz),
// valid for x < (a + 1) / (a + b + 2).
double beta_continued_fraction(double a, double b, double x) {
  constexpr double tiny = 1e-300, eps = 1e-15;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  if (std::fabs(d) < tiny) d = tiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 500; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((a + m2 - 1) * (a + m2));
    d = 1 + aa * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1 + aa / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1));
    d = 1 + aa * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1 + aa / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::fabs(del - 1) < eps) break;
  }
  return h;
}

double regularized_incomplete_beta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front =
      std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1) / (a + b + 2)) return front * beta_continued_fraction(a, b, x) / a;
  return 1 - front * beta_continued_fraction(b, a, 1 - x) / b;
}
}  // namespace

double student_t_two_sided_p(double t, double dof) {
  if (!std::isfinite(t)) return 0;
  return regularized_incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t));
}

Trend trend_test(const std::vector<double>& x, const BlockEstimate& e) {
  Trend t;
  const long n = static_cast<long>(x.size());
  if (n < 8) return t;
  // The block length from the series less its straight-line fit: a drift adds slow variation,
  // and the block analysis of the series itself then picks blocks several times longer (for a
  // drift of about one standard deviation over 4000 samples: 512 instead of 128), leaving too
  // few blocks to see that very drift.
  double sx = 0, sxt = 0;
  const double tc = 0.5 * (n - 1), var_t = (static_cast<double>(n) * n - 1) / 12.0;
  for (long k = 0; k < n; ++k) {
    sx += x[k];
    sxt += (k - tc) * x[k];
  }
  const double mean = sx / n, raw_slope = sxt / n / var_t;
  std::vector<double> residual(n);
  for (long k = 0; k < n; ++k) residual[k] = x[k] - mean - raw_slope * (k - tc);
  const long b = std::max<long>(1, block_average(residual).block_size);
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
  t.blocks = nb;
  t.p_value = t.slope_stderr > 0 ? student_t_two_sided_p(t.t, static_cast<double>(nb - 2)) : (t.slope != 0 ? 0.0 : 1.0);
  t.change = t.slope * n;
  t.drifting = t.p_value < kDriftFalseAlarm && std::fabs(t.change) > 2.0 * e.stderr_;
  return t;
}

}  // namespace grains
