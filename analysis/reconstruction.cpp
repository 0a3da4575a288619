#include "analysis/reconstruction.hpp"

#include <algorithm>
#include <cmath>

namespace grains::analysis {

namespace {

double safe_err(double e) { return std::isfinite(e) ? std::fabs(e) : 0.0; }

// ln of a positive value and the error of that ln.
struct LogValue {
  double value, err;
  bool ok;
};
LogValue log_of(const Value& v) {
  if (!(v.mean > 0)) return {0, 0, false};
  return {std::log(v.mean), safe_err(v.stderr_) / v.mean, true};
}

// Interpolation at fraction t in [0, 1] between a and b, whose fraction itself has error sig_t:
// linear in ln when both are positive, otherwise linear.
Value interpolate(const Value& a, const Value& b, double t, double sig_t) {
  const LogValue la = log_of(a), lb = log_of(b);
  if (la.ok && lb.ok) {
    const double l = (1 - t) * la.value + t * lb.value;
    const double e = std::hypot(std::hypot((1 - t) * la.err, t * lb.err), (lb.value - la.value) * sig_t);
    const double v = std::exp(l);
    return {v, v * e};
  }
  const double v = (1 - t) * a.mean + t * b.mean;
  const double e = std::hypot(std::hypot((1 - t) * safe_err(a.stderr_), t * safe_err(b.stderr_)), (b.mean - a.mean) * sig_t);
  return {v, e};
}

}  // namespace

namespace {
// Two set values (a shear rate, a Sigma_yy) are the same to 1e-6 relative.
bool same_value(double a, double b) { return std::fabs(a - b) <= 1e-6 * std::max(std::fabs(a), std::fabs(b)); }

// The fixed-normal-stress points grouped by one set value key(p) (same_value), kept
// in the group's member `value`; each group sorted by `order`, the groups by their value.
template <class Group, class Key, class Order>
std::vector<Group> group_fixed_normal_stress(const std::vector<StatePoint>& points, double Group::*value, Key key,
                                             Order order) {
  std::vector<Group> out;
  for (const StatePoint& p : points) {
    if (p.protocol != "fixed_normal_stress") continue;
    const double k = key(p);
    auto it = std::find_if(out.begin(), out.end(),
                           [&](const Group& g) { return same_value(g.*value, k); });
    if (it == out.end()) {
      Group g{};
      g.*value = k;
      out.push_back(g);
      it = out.end() - 1;
    }
    it->points.push_back(p);
  }
  for (Group& g : out) std::sort(g.points.begin(), g.points.end(), order);
  std::sort(out.begin(), out.end(), [value](const Group& a, const Group& b) { return a.*value < b.*value; });
  return out;
}
}  // namespace

RateNumber rate_number_of(const std::vector<StatePoint>& points) {
  bool any = false;
  for (const StatePoint& p : points) {
    if (p.protocol != "fixed_normal_stress") continue;
    if (!std::isfinite(p.viscous_number.mean)) return RateNumber::I;
    any = true;
  }
  return any ? RateNumber::J : RateNumber::I;
}

const char* rate_number_name(RateNumber x) { return x == RateNumber::J ? "J" : "I"; }

std::vector<FixedStressCurve> fixed_stress_curves(const std::vector<StatePoint>& points) {
  return group_fixed_normal_stress<FixedStressCurve>(
      points, &FixedStressCurve::sigma_yy, [](const StatePoint& p) { return p.set_sigma_yy; },
      [](const StatePoint& a, const StatePoint& b) { return a.set_shear_rate < b.set_shear_rate; });
}

std::vector<FixedRateLine> fixed_rate_lines(const std::vector<StatePoint>& points) {
  return group_fixed_normal_stress<FixedRateLine>(
      points, &FixedRateLine::shear_rate, [](const StatePoint& p) { return p.set_shear_rate; },
      [](const StatePoint& a, const StatePoint& b) { return a.inertial_number.mean < b.inertial_number.mean; });
}

namespace {

// The point where phi, linear between state points a and b in the edge's parameter, equals the
// target at fraction t of the way: every quantity interpolated at that fraction, the fraction's
// error from the two phi errors. A positive exact_rate is the rate both ends share (a fixed-rate
// crossing): it is taken as is, with no error. Leaves set_sigma_yy, along and segment to the caller.
ReconstructedPoint crossing(const StatePoint& a, const StatePoint& b, double phi, double& t,
                            double exact_rate = 0) {
  const double dphi = b.phi.mean - a.phi.mean;
  t = (phi - a.phi.mean) / dphi;
  const double sig_t = std::hypot((1 - t) * safe_err(a.phi.stderr_), t * safe_err(b.phi.stderr_)) / std::fabs(dphi);
  // The shear rate: measured (equal to the set one for these protocols), linear in ln.
  const Value ga = a.shear_rate.mean > 0 ? a.shear_rate : Value{a.set_shear_rate, 0};
  const Value gb = b.shear_rate.mean > 0 ? b.shear_rate : Value{b.set_shear_rate, 0};
  ReconstructedPoint r;
  r.shear_rate = exact_rate > 0 ? Value{exact_rate, 0.0} : interpolate(ga, gb, t, sig_t);
  r.sigma_xy = interpolate(a.sigma_xy, b.sigma_xy, t, sig_t);
  r.sigma_yy = interpolate(a.sigma_yy, b.sigma_yy, t, sig_t);
  r.mu = interpolate(a.mu, b.mu, t, sig_t);
  r.inertial_number = r.sigma_yy.mean > 0 ? r.shear_rate.mean / std::sqrt(r.sigma_yy.mean) : NAN;
  return r;
}

}  // namespace

const char* along_name(ReconstructedPoint::Along a) {
  return a == ReconstructedPoint::Along::shear_rate ? "shear_rate" : "sigma_yy";
}

std::vector<FixedVolumeCurve> reconstruct_fixed_volume(const std::vector<FixedStressCurve>& curves,
                                                       const std::vector<double>& targets) {
  std::vector<FixedVolumeCurve> out;
  for (double phi : targets) {
    // Crossings on each fixed-Sigma_yy curve, between consecutive shear rates (in rate order).
    std::vector<std::vector<ReconstructedPoint>> on_curve(curves.size());
    for (std::size_t j = 0; j < curves.size(); ++j) {
      const FixedStressCurve& c = curves[j];
      const std::size_t n = c.points.size();
      for (std::size_t k = 0; k + 1 < n; ++k) {
        const StatePoint& a = c.points[k];
        const StatePoint& b = c.points[k + 1];
        const double pa = a.phi.mean - phi, pb = b.phi.mean - phi;
        // Half-open brackets [a, b) so a target at a state point counts once; the last closes.
        const bool crosses = (pa == 0) || (pa * pb < 0) || (pb == 0 && k + 2 == n);
        if (!crosses || a.phi.mean == b.phi.mean) continue;
        if (!(a.set_shear_rate > 0 && b.set_shear_rate > 0)) continue;
        double t = 0;
        ReconstructedPoint r = crossing(a, b, phi, t);
        r.along = ReconstructedPoint::Along::sigma_yy;
        r.set_sigma_yy = c.sigma_yy;
        r.segment = static_cast<int>(k);
        on_curve[j].push_back(r);
      }
      for (ReconstructedPoint& r : on_curve[j]) r.multiple_crossings = on_curve[j].size() > 1;
    }
    // Crossings at a fixed shear rate between consecutive curves that both sampled it, strip by
    // strip. Strict brackets: a target exactly at a state point is its curve's crossing.
    struct AtRate {
      ReconstructedPoint p;
      double rate, t;
    };
    std::vector<std::vector<AtRate>> in_strip(curves.empty() ? 0 : curves.size() - 1);
    for (std::size_t j = 0; j + 1 < curves.size(); ++j) {
      const FixedStressCurve& A = curves[j];
      const FixedStressCurve& B = curves[j + 1];
      if (!(A.sigma_yy > 0 && B.sigma_yy > 0)) continue;
      for (const StatePoint& a : A.points)
        for (const StatePoint& b : B.points) {
          if (!(a.set_shear_rate > 0) || !same_value(a.set_shear_rate, b.set_shear_rate)) continue;
          if (!((a.phi.mean - phi) * (b.phi.mean - phi) < 0)) continue;
          double t = 0;
          // Both ends at the rate these protocols impose: exact, whatever the fraction.
          ReconstructedPoint r = crossing(a, b, phi, t, a.set_shear_rate);
          r.along = ReconstructedPoint::Along::shear_rate;
          r.set_sigma_yy = std::exp((1 - t) * std::log(A.sigma_yy) + t * std::log(B.sigma_yy));
          r.segment = static_cast<int>(j);
          in_strip[j].push_back({r, a.set_shear_rate, t});
        }
    }
    // A rate line that crosses the target in more than one strip: phi not monotonic in Sigma_yy.
    for (auto& strip : in_strip)
      for (AtRate& v : strip) {
        int n = 0;
        for (const auto& other : in_strip)
          for (const AtRate& w : other) n += same_value(w.rate, v.rate);
        v.p.multiple_crossings = n > 1;
      }
    // The contour in order: each curve's crossings, then the strip above it, whose crossings run
    // from the lower curve's crossing toward the upper one's (one each: the contour is monotonic
    // in the rate inside the strip); where an end is missing (the contour leaves the sampled
    // rates) away from or toward the one there is; with neither, or several, by Sigma_yy.
    FixedVolumeCurve fv;
    fv.phi = phi;
    for (std::size_t j = 0; j < curves.size(); ++j) {
      fv.points.insert(fv.points.end(), on_curve[j].begin(), on_curve[j].end());
      if (j + 1 >= curves.size()) break;
      std::vector<AtRate>& strip = in_strip[j];
      const std::vector<ReconstructedPoint>&lo = on_curve[j], &hi = on_curve[j + 1];
      auto key = [&](const AtRate& v) {
        const double l = std::log(v.rate);
        if (lo.size() == 1 && hi.size() == 1)
          return hi[0].shear_rate.mean >= lo[0].shear_rate.mean ? l : -l;
        if (lo.size() == 1 && hi.empty()) return std::fabs(l - std::log(lo[0].shear_rate.mean));
        if (lo.empty() && hi.size() == 1) return -std::fabs(l - std::log(hi[0].shear_rate.mean));
        return v.t;
      };
      std::stable_sort(strip.begin(), strip.end(), [&](const AtRate& a, const AtRate& b) { return key(a) < key(b); });
      for (const AtRate& v : strip) fv.points.push_back(v.p);
    }
    out.push_back(std::move(fv));
  }
  return out;
}

std::vector<double> default_phi_targets(const std::vector<FixedStressCurve>& curves, int count) {
  std::vector<std::pair<double, double>> ranges;
  for (const FixedStressCurve& c : curves) {
    if (c.points.size() < 2) continue;
    double lo = INFINITY, hi = -INFINITY;
    for (const StatePoint& p : c.points) {
      lo = std::min(lo, p.phi.mean);
      hi = std::max(hi, p.phi.mean);
    }
    ranges.emplace_back(lo, hi);
  }
  if (ranges.size() < 2 || count < 1) return {};
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& r : ranges) {
    lo = std::min(lo, r.first);
    hi = std::max(hi, r.second);
  }
  // The phi range covered by at least two curves.
  const int grid = 2000;
  double a = NAN, b = NAN;
  for (int k = 0; k <= grid; ++k) {
    const double phi = lo + (hi - lo) * k / grid;
    int covering = 0;
    for (const auto& r : ranges) covering += phi >= r.first && phi <= r.second;
    if (covering >= 2) {
      if (std::isnan(a)) a = phi;
      b = phi;
    }
  }
  if (std::isnan(a) || !(b > a)) return {};
  std::vector<double> out;
  for (int k = 0; k < count; ++k) {
    const double phi = a + (b - a) * (k + 0.5) / count;
    const double rounded = std::round(phi * 1e4) / 1e4;
    if (out.empty() || rounded != out.back()) out.push_back(rounded);
  }
  return out;
}

std::vector<CurveValue> evaluate_at_rate(const FixedVolumeCurve& curve, double rate) {
  std::vector<CurveValue> out;
  if (!(rate > 0)) return out;
  const double lg = std::log(rate);
  for (std::size_t k = 0; k + 1 < curve.points.size(); ++k) {
    const ReconstructedPoint& p = curve.points[k];
    const ReconstructedPoint& q = curve.points[k + 1];
    if (!(p.shear_rate.mean > 0 && q.shear_rate.mean > 0)) continue;
    const double lp = std::log(p.shear_rate.mean), lq = std::log(q.shear_rate.mean);
    const double dp = lp - lg, dq = lq - lg;
    const bool brackets = dp == 0 || dp * dq < 0 || (dq == 0 && k + 2 == curve.points.size());
    if (!brackets || lp == lq) continue;
    const double u = (lg - lp) / (lq - lp);
    // The rate error of the two ends moves the point along the curve: add slope x that error.
    const double sig_lg = (1 - u) * safe_err(p.shear_rate.stderr_) / p.shear_rate.mean +
                          u * safe_err(q.shear_rate.stderr_) / q.shear_rate.mean;
    auto along = [&](const Value& a, const Value& b) {
      Value v = interpolate(a, b, u, 0.0);
      if (a.mean > 0 && b.mean > 0) {
        const double slope = (std::log(b.mean) - std::log(a.mean)) / (lq - lp);
        v.stderr_ = std::hypot(v.stderr_, v.mean * slope * sig_lg);
      }
      return v;
    };
    CurveValue cv;
    cv.sigma_xy = along(p.sigma_xy, q.sigma_xy);
    cv.sigma_yy = along(p.sigma_yy, q.sigma_yy);
    cv.set_sigma_yy_lo = p.set_sigma_yy;
    cv.set_sigma_yy_hi = q.set_sigma_yy;
    out.push_back(cv);
  }
  return out;
}

std::vector<DirectComparison> compare_with_direct(const std::vector<FixedStressCurve>& curves,
                                                  const std::vector<StatePoint>& fixed_volume_points) {
  std::vector<DirectComparison> out;
  for (const StatePoint& d : fixed_volume_points) {
    if (d.protocol != "fixed_volume") continue;
    DirectComparison c;
    c.direct = d;
    const std::vector<FixedVolumeCurve> fv = reconstruct_fixed_volume(curves, {d.set_phi});
    c.reconstructed = evaluate_at_rate(fv.front(), d.set_shear_rate);
    for (const CurveValue& r : c.reconstructed) {
      const double ex = std::hypot(safe_err(d.sigma_xy.stderr_), r.sigma_xy.stderr_);
      const double ey = std::hypot(safe_err(d.sigma_yy.stderr_), r.sigma_yy.stderr_);
      c.z_sigma_xy.push_back(ex > 0 ? (d.sigma_xy.mean - r.sigma_xy.mean) / ex : NAN);
      c.z_sigma_yy.push_back(ey > 0 ? (d.sigma_yy.mean - r.sigma_yy.mean) / ey : NAN);
    }
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace grains::analysis
