#include "analysis/flow_exponents.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace grains::analysis {

namespace {

struct LogPoint {
  double rate, x, y, sy;  // x = ln rate, y = ln Sigma, sy = its standard error
};

// Weighted least squares y = a + n x: n and its standard error, and chi^2 per degree of freedom.
FlowExponent fit_line(const std::vector<LogPoint>& pts) {
  double w = 0, wx = 0, wy = 0, wxx = 0, wxy = 0;
  for (const LogPoint& p : pts) {
    const double wi = 1.0 / (p.sy * p.sy);
    w += wi;
    wx += wi * p.x;
    wy += wi * p.y;
    wxx += wi * p.x * p.x;
    wxy += wi * p.x * p.y;
  }
  const double det = w * wxx - wx * wx;
  FlowExponent f;
  f.fit = true;
  f.points = static_cast<int>(pts.size());
  f.rate_lo = pts.front().rate;
  f.rate_hi = pts.back().rate;
  f.exponent.mean = (w * wxy - wx * wy) / det;
  f.exponent.stderr_ = std::sqrt(w / det);
  const double a = (wy - f.exponent.mean * wx) / w;
  double chi2 = 0;
  for (const LogPoint& p : pts) chi2 += std::pow((p.y - a - f.exponent.mean * p.x) / p.sy, 2);
  f.chi2_per_dof = chi2 / static_cast<double>(pts.size() - 2);
  return f;
}

}  // namespace

std::vector<FlowExponent> flow_exponents(const std::vector<StatePoint>& points, double fit_max_rate) {
  std::map<double, std::vector<const StatePoint*>> by_phi;
  for (const StatePoint& p : points)
    if (p.protocol == "fixed_volume" && p.set_shear_rate > 0) by_phi[p.set_phi].push_back(&p);
  std::vector<FlowExponent> out;
  for (auto& [phi, pts] : by_phi) {
    std::sort(pts.begin(), pts.end(), [](const StatePoint* a, const StatePoint* b) { return a->set_shear_rate < b->set_shear_rate; });
    for (const char* q : {"sigma_xy", "sigma_yy"}) {
      std::vector<LogPoint> lp;
      for (const StatePoint* p : pts) {
        const Value& v = std::string(q) == "sigma_xy" ? p->sigma_xy : p->sigma_yy;
        if (!(v.mean > 0) || !(v.stderr_ > 0) || !std::isfinite(v.stderr_)) continue;  // no log, no weight
        lp.push_back({p->set_shear_rate, std::log(p->set_shear_rate), std::log(v.mean), v.stderr_ / v.mean});
      }
      for (std::size_t k = 0; k + 1 < lp.size(); ++k) {
        FlowExponent e;
        e.phi = phi;
        e.quantity = q;
        e.rate_lo = lp[k].rate;
        e.rate_hi = lp[k + 1].rate;
        e.points = 2;
        const double dx = lp[k + 1].x - lp[k].x;
        e.exponent.mean = (lp[k + 1].y - lp[k].y) / dx;
        e.exponent.stderr_ = std::hypot(lp[k + 1].sy, lp[k].sy) / dx;
        out.push_back(e);
      }
      std::vector<LogPoint> low;
      for (const LogPoint& p : lp)
        if (p.rate <= fit_max_rate * (1 + 1e-9)) low.push_back(p);
      if (low.size() >= 3) {
        FlowExponent f = fit_line(low);
        f.phi = phi;
        f.quantity = q;
        out.push_back(f);
      }
    }
  }
  return out;
}

}  // namespace grains::analysis
