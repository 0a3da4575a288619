#include "analysis/slopes.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/random.hpp"

namespace grains::analysis {

namespace {

double err(double e) { return std::isfinite(e) ? std::fabs(e) : 0.0; }

// Standard normal deviate (Box-Muller on the project's portable uniform generator).
double normal(Random& rng) {
  double u = rng.uniform();
  while (u <= 0) u = rng.uniform();
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * 3.14159265358979323846 * rng.uniform());
}

// Robust spread of Monte Carlo draws: 1.4826 x the median absolute deviation (a ratio with a
// denominator near zero has heavy tails that would dominate a plain standard deviation).
double robust_sd(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.size() < 3) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  const double med = v[v.size() / 2];
  for (double& x : v) x = std::fabs(x - med);
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return 1.4826 * v[v.size() / 2];
}

bool same(double a, double b) { return std::fabs(a - b) <= 1e-6 * std::max(std::fabs(a), std::fabs(b)); }

// ln(rate) where phi(ln rate), piecewise linear through the nodes, equals target: all crossings.
std::vector<double> crossings(const std::vector<double>& lg, const std::vector<double>& phi, double target) {
  std::vector<double> out;
  const std::size_t n = lg.size();
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double pa = phi[k] - target, pb = phi[k + 1] - target;
    const bool crosses = pa == 0 || pa * pb < 0 || (pb == 0 && k + 2 == n);
    if (!crosses || phi[k] == phi[k + 1]) continue;
    const double t = (target - phi[k]) / (phi[k + 1] - phi[k]);
    out.push_back(lg[k] + t * (lg[k + 1] - lg[k]));
  }
  return out;
}

}  // namespace

double one_sided_p(const Value& slope, int sign) {
  const double m = sign * slope.mean, e = slope.stderr_;
  if (!std::isfinite(m) || !std::isfinite(e) || e < 0) return 1.0;
  if (e == 0) return m > 0 ? 0.0 : 1.0;
  return 0.5 * std::erfc(m / e / std::sqrt(2.0));
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  const std::size_t m = p.size();
  std::vector<std::size_t> order(m);
  for (std::size_t k = 0; k < m; ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p[a] < p[b]; });
  std::vector<double> out(m);
  double running = 0;
  for (std::size_t j = 0; j < m; ++j) {
    running = std::max(running, std::min(1.0, static_cast<double>(m - j) * p[order[j]]));
    out[order[j]] = running;
  }
  return out;
}

std::vector<Slope> finite_difference_slopes(const std::vector<Value>& x, const std::vector<Value>& y) {
  std::vector<Slope> out;
  for (std::size_t k = 0; k + 1 < std::min(x.size(), y.size()); ++k) {
    const double dx = x[k + 1].mean - x[k].mean;
    if (dx == 0) continue;
    Slope s;
    s.x_lo = x[k].mean;
    s.x_hi = x[k + 1].mean;
    s.x_mid = s.x_lo > 0 && s.x_hi > 0 ? std::sqrt(s.x_lo * s.x_hi) : 0.5 * (s.x_lo + s.x_hi);
    s.slope.mean = (y[k + 1].mean - y[k].mean) / dx;
    // d slope / d y = +-1/dx; d slope / d x = +-slope/dx.
    // A missing error of y (NaN: one realisation under the scatter rule) leaves the slope's
    // error unknown (NaN: not significant, no family-wise evidence), never zero; one of x
    // counts as none.
    const double ey = std::hypot(std::fabs(y[k].stderr_), std::fabs(y[k + 1].stderr_));
    const double ex = std::hypot(err(x[k].stderr_), err(x[k + 1].stderr_));
    s.slope.stderr_ = std::hypot(ey, s.slope.mean * ex) / std::fabs(dx);
    s.sign = s.slope.mean > 0 ? 1 : (s.slope.mean < 0 ? -1 : 0);
    s.significant = std::fabs(s.slope.mean) > 2 * s.slope.stderr_;
    out.push_back(s);
  }
  return out;
}

std::vector<Window> sign_windows(const std::vector<Slope>& slopes, int sign, const std::string& family,
                                 double family_value, const std::string& derivative) {
  std::vector<Window> out;
  bool open = false;
  for (const Slope& s : slopes) {
    if (s.sign == sign) {
      if (!open) {
        Window w;
        w.family = family;
        w.family_value = family_value;
        w.derivative = derivative;
        w.sign = sign;
        w.x_lo = std::min(s.x_lo, s.x_hi);
        w.x_hi = std::max(s.x_lo, s.x_hi);
        out.push_back(w);
        open = true;
      }
      Window& w = out.back();
      w.x_lo = std::min({w.x_lo, s.x_lo, s.x_hi});
      w.x_hi = std::max({w.x_hi, s.x_lo, s.x_hi});
      ++w.intervals;
      w.significant_intervals += s.significant;
    } else {
      open = false;
    }
  }
  return out;
}

SlopeAnalysis analyse_slopes(const std::vector<FixedStressCurve>& curves, const std::vector<FixedRateLine>& lines,
                             RateNumber x) {
  SlopeAnalysis a;
  const std::string dmu = std::string("dmu_d") + rate_number_name(x), dphi = std::string("dphi_d") + rate_number_name(x);
  std::vector<std::size_t> window_set;  // the set each window was found in
  auto add = [&](const std::string& family, double value, const std::string& derivative,
                 const std::vector<StatePoint>& points, Value StatePoint::*y, const std::vector<int>& signs) {
    std::vector<StatePoint> sorted = points;
    std::sort(sorted.begin(), sorted.end(),
              [x](const StatePoint& p, const StatePoint& q) { return rate_of(p, x).mean < rate_of(q, x).mean; });
    std::vector<Value> xs, ys;
    for (const StatePoint& p : sorted) {
      xs.push_back(rate_of(p, x));
      ys.push_back(p.*y);
    }
    SlopeSet set{family, value, derivative, finite_difference_slopes(xs, ys)};
    for (int sign : signs)
      for (const Window& w : sign_windows(set.slopes, sign, family, value, derivative)) {
        a.windows.push_back(w);
        window_set.push_back(a.sets.size());
      }
    a.sets.push_back(std::move(set));
  };
  for (const FixedStressCurve& c : curves) {
    add("sigma_yy", c.sigma_yy, dmu, c.points, &StatePoint::mu, {-1});
    add("sigma_yy", c.sigma_yy, dphi, c.points, &StatePoint::phi, {-1, +1});
  }
  for (const FixedRateLine& l : lines) {
    if (l.points.size() < 2) continue;
    add("shear_rate", l.shear_rate, dphi, l.points, &StatePoint::phi, {+1, -1});
  }
  // Each window's family-wise p: Holm over every interval of its derivative and kind of curve,
  // tested one-sided for its sign; the window's is the smallest of its own intervals'. (Each
  // sign is its own family: the question is whether a window of that sign exists.) Adjusted
  // once per family, shared by its windows.
  struct Family {
    std::vector<std::pair<std::size_t, std::size_t>> at;  // (set, slope) of each interval tested
    std::vector<double> adjusted;
  };
  std::map<std::tuple<std::string, std::string, int>, Family> families;
  for (std::size_t k = 0; k < a.windows.size(); ++k) {
    Window& w = a.windows[k];
    auto [it, fresh] = families.try_emplace({w.derivative, w.family, w.sign});
    Family& fam = it->second;
    if (fresh) {
      std::vector<double> p;
      for (std::size_t j = 0; j < a.sets.size(); ++j) {
        const SlopeSet& set = a.sets[j];
        if (set.derivative != w.derivative || set.family != w.family) continue;
        for (std::size_t i = 0; i < set.slopes.size(); ++i) {
          p.push_back(one_sided_p(set.slopes[i].slope, w.sign));
          fam.at.emplace_back(j, i);
        }
      }
      fam.adjusted = holm_adjust(p);
    }
    w.tested = static_cast<int>(fam.at.size());
    for (std::size_t n = 0; n < fam.at.size(); ++n) {
      if (fam.at[n].first != window_set[k]) continue;
      const Slope& s = a.sets[fam.at[n].first].slopes[fam.at[n].second];
      const double lo = std::min(s.x_lo, s.x_hi), hi = std::max(s.x_lo, s.x_hi);
      if (s.sign == w.sign && lo >= w.x_lo && hi <= w.x_hi) w.holm_p = std::min(w.holm_p, fam.adjusted[n]);
    }
  }
  return a;
}

std::vector<IdentityCheck> check_slope_identity(const std::vector<FixedStressCurve>& curves,
                                                const std::vector<double>& targets, int mc, unsigned long seed) {
  std::vector<IdentityCheck> out;
  for (std::size_t j = 0; j + 1 < curves.size(); ++j) {
    const FixedStressCurve& A = curves[j];
    const FixedStressCurve& B = curves[j + 1];
    // The shear rates both curves have: the columns of the grid cell.
    std::vector<const StatePoint*> pa, pb;
    for (const StatePoint& p : A.points)
      for (const StatePoint& q : B.points)
        if (same(p.set_shear_rate, q.set_shear_rate) && p.set_shear_rate > 0) {
          pa.push_back(&p);
          pb.push_back(&q);
        }
    if (pa.size() < 2) continue;
    std::vector<double> lg;
    for (const StatePoint* p : pa) lg.push_back(std::log(p->set_shear_rate));
    const double lsa = std::log(A.sigma_yy), lsb = std::log(B.sigma_yy);

    // Both quantities for given phi values of the two rows; false when undefined.
    struct Eval {
      double lgm = 0, dphi_sigma = 0, dphi_rate = 0, predicted = 0, reconstructed = 0;
      bool same_cell = false;
    };
    auto cell_of = [&](double x) {
      std::size_t i = 0;
      while (i + 2 < lg.size() && x > lg[i + 1]) ++i;
      return i;
    };
    auto evaluate = [&](const std::vector<double>& fa, const std::vector<double>& fb, double target, Eval& e) {
      const std::vector<double> ca = crossings(lg, fa, target), cb = crossings(lg, fb, target);
      if (ca.size() != 1 || cb.size() != 1 || ca[0] == cb[0]) return false;
      e.lgm = 0.5 * (ca[0] + cb[0]);
      const double lsm = 0.5 * (lsa + lsb);
      std::size_t i = 0;
      while (i + 2 < lg.size() && e.lgm > lg[i + 1]) ++i;
      if (e.lgm < lg[i] || e.lgm > lg[i + 1]) return false;  // outside the grid: no extrapolation
      const double dl = lg[i + 1] - lg[i], ds = lsb - lsa;
      const double w = (e.lgm - lg[i]) / dl, u = 0.5;
      const double f_lg = ((1 - u) * (fa[i + 1] - fa[i]) + u * (fb[i + 1] - fb[i])) / dl;  // dphi/dln gdot
      const double f_ls = ((1 - w) * (fb[i] - fa[i]) + w * (fb[i + 1] - fa[i + 1])) / ds;  // dphi/dln Sigma
      const double gm = std::exp(e.lgm), sm = std::exp(lsm), im = gm / std::sqrt(sm);
      e.dphi_sigma = f_lg / im;          // dI/I = dln gdot at fixed Sigma_yy
      e.dphi_rate = -2.0 * f_ls / im;    // dI/I = -dln Sigma / 2 at fixed gdot
      e.predicted = (2.0 * sm / gm) * e.dphi_sigma / e.dphi_rate;
      e.reconstructed = (lsb - lsa) / (cb[0] - ca[0]) * sm / gm;  // dln Sigma/dln gdot x Sigma/gdot
      e.same_cell = cell_of(ca[0]) == i && cell_of(cb[0]) == i;
      return true;
    };
    std::vector<double> fa, fb, ea, eb;
    for (std::size_t k = 0; k < pa.size(); ++k) {
      fa.push_back(pa[k]->phi.mean);
      fb.push_back(pb[k]->phi.mean);
      ea.push_back(err(pa[k]->phi.stderr_));
      eb.push_back(err(pb[k]->phi.stderr_));
    }
    for (double target : targets) {
      Eval e;
      if (!evaluate(fa, fb, target, e)) continue;
      IdentityCheck c;
      c.phi = target;
      c.set_sigma_yy_lo = A.sigma_yy;
      c.set_sigma_yy_hi = B.sigma_yy;
      c.shear_rate_mid = std::exp(e.lgm);
      c.sigma_yy_mid = std::sqrt(A.sigma_yy * B.sigma_yy);
      c.inertial_number_mid = c.shear_rate_mid / std::sqrt(c.sigma_yy_mid);
      c.dphi_dI_at_sigma.mean = e.dphi_sigma;
      c.dphi_dI_at_rate.mean = e.dphi_rate;
      c.predicted.mean = e.predicted;
      c.reconstructed.mean = e.reconstructed;
      // Monte Carlo over the phi errors of both rows.
      Random rng(seed + 7919 * j);
      std::vector<double> s1, s2, s3, s4;
      for (int m = 0; m < mc; ++m) {
        std::vector<double> ga = fa, gb = fb;
        for (std::size_t k = 0; k < ga.size(); ++k) {
          ga[k] += ea[k] * normal(rng);
          gb[k] += eb[k] * normal(rng);
        }
        Eval d;
        if (!evaluate(ga, gb, target, d)) continue;
        s1.push_back(d.dphi_sigma);
        s2.push_back(d.dphi_rate);
        s3.push_back(d.predicted);
        s4.push_back(d.reconstructed);
      }
      c.dphi_dI_at_sigma.stderr_ = robust_sd(s1);
      c.dphi_dI_at_rate.stderr_ = robust_sd(s2);
      c.predicted.stderr_ = robust_sd(s3);
      c.reconstructed.stderr_ = robust_sd(s4);
      c.same_sign = (c.predicted.mean > 0) == (c.reconstructed.mean > 0);
      c.same_cell = e.same_cell;
      out.push_back(c);
    }
  }
  return out;
}

}  // namespace grains::analysis
