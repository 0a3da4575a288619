// Reconstruction of fixed-volume curves from fixed-Sigma_yy data on synthetic smooth
// phi(gdot_d, Sigma_yy): exact where the interpolation is exact, converging at second order
// otherwise, S-shaped where dphi/dI|gdot > 0; slopes, sign windows and the identity
// dSigma_yy/dgdot|phi = (2 Sigma_yy/gdot)(dphi/dI|Sigma)/(dphi/dI|gdot).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <functional>

#include "analysis/reconstruction.hpp"
#include "analysis/slopes.hpp"

using namespace grains::analysis;

namespace {

using PhiModel = std::function<double(double rate, double sigma)>;
using StressModel = std::function<double(double rate, double sigma)>;  // Sigma_xy

std::vector<double> log_grid(double lo, double hi, int n) {
  std::vector<double> v;
  for (int k = 0; k < n; ++k) v.push_back(lo * std::pow(hi / lo, n > 1 ? static_cast<double>(k) / (n - 1) : 0.0));
  return v;
}

// Fixed-normal-stress state points on a rectangular grid, values from the models, with errors.
std::vector<StatePoint> grid_points(const std::vector<double>& sigmas, const std::vector<double>& rates, const PhiModel& phi,
                                    const StressModel& sxy, double phi_err = 0.0, double rel_err = 0.0) {
  std::vector<StatePoint> out;
  for (double s : sigmas)
    for (double g : rates) {
      StatePoint p;
      p.protocol = "fixed_normal_stress";
      p.set_sigma_yy = s;
      p.set_shear_rate = g;
      p.realisations = 1;
      p.phi = {phi(g, s), phi_err};
      p.sigma_yy = {s, rel_err * s};
      p.sigma_xy = {sxy(g, s), rel_err * sxy(g, s)};
      p.mu = {sxy(g, s) / s, rel_err * sxy(g, s) / s};
      p.shear_rate = {g, 0};
      p.inertial_number = {g / std::sqrt(s), 0};
      out.push_back(p);
    }
  return out;
}

// phi linear in ln gdot and ln Sigma, Sigma_xy a power law: piecewise-linear interpolation in
// ln gdot (and in ln Sigma_xy) is exact.
const double kA = 0.012, kB = 0.008;
double phi_loglinear(double g, double s) { return 0.60 - kA * std::log(g / 1e-3) + kB * std::log(s / 1e-3); }
double sxy_powerlaw(double g, double s) { return 0.4 * std::pow(s, 0.9) * std::pow(g, 0.1); }
double exact_rate(double phi, double s) { return 1e-3 * std::exp((0.60 + kB * std::log(s / 1e-3) - phi) / kA); }

// The crossings on fixed-Sigma_yy curves only (the paper's points of equal phi).
std::vector<ReconstructedPoint> on_curves(const FixedVolumeCurve& c) {
  std::vector<ReconstructedPoint> out;
  for (const ReconstructedPoint& p : c.points)
    if (p.along == ReconstructedPoint::Along::sigma_yy) out.push_back(p);
  return out;
}

}  // namespace

TEST(Reconstruction, ExactForAModelTheInterpolationRepresents) {
  const std::vector<double> sigmas = {1e-3, 2e-3, 4e-3}, rates = log_grid(1e-4, 1e-2, 5);
  const auto curves = fixed_stress_curves(grid_points(sigmas, rates, phi_loglinear, sxy_powerlaw));
  ASSERT_EQ(curves.size(), 3u);
  const std::vector<double> targets = {0.58, 0.59, 0.6, 0.605};
  const auto rec = reconstruct_fixed_volume(curves, targets);
  ASSERT_EQ(rec.size(), targets.size());
  int points = 0;
  for (const FixedVolumeCurve& c : rec) {
    for (const ReconstructedPoint& p : c.points) {
      const double g = exact_rate(c.phi, p.set_sigma_yy);
      EXPECT_NEAR(p.shear_rate.mean / g, 1.0, 1e-10) << "phi " << c.phi << " sigma " << p.set_sigma_yy;
      EXPECT_NEAR(p.sigma_xy.mean / sxy_powerlaw(g, p.set_sigma_yy), 1.0, 1e-10);
      EXPECT_NEAR(p.sigma_yy.mean / p.set_sigma_yy, 1.0, 1e-12);
      EXPECT_NEAR(p.inertial_number, g / std::sqrt(p.set_sigma_yy), 1e-10 * p.inertial_number);
      EXPECT_FALSE(p.multiple_crossings);
      ++points;
    }
    // Sorted by Sigma_yy; at fixed phi the rate rises with Sigma_yy in this model.
    for (std::size_t k = 1; k < c.points.size(); ++k) {
      EXPECT_GT(c.points[k].set_sigma_yy, c.points[k - 1].set_sigma_yy);
      EXPECT_GT(c.points[k].shear_rate.mean, c.points[k - 1].shear_rate.mean);
    }
  }
  // phi = 0.6 lies on all three curves; 0.58 only on the two whose rates reach that low phi.
  EXPECT_EQ(on_curves(rec[2]).size(), 3u);
  EXPECT_EQ(on_curves(rec[0]).size(), 2u);
  // Between them, the crossings at the shear rates both neighbouring curves sampled (exact too:
  // phi is linear in ln Sigma_yy at fixed rate).
  EXPECT_GT(rec[1].points.size(), on_curves(rec[1]).size());  // 0.59: at 3.16e-3
  EXPECT_GE(points, 10);
  // A target outside every curve: an empty curve, not an extrapolation.
  EXPECT_TRUE(reconstruct_fixed_volume(curves, {0.7}).front().points.empty());
}

TEST(Reconstruction, PropagatesThePhiErrorsToTheRate) {
  // Two points a, b on one curve; target at t = 1/4: ln gdot* = ln ga + t ln(gb/ga), with
  // sigma_t = sqrt(((1-t) ea)^2 + (t eb)^2) / |phi_b - phi_a|.
  const double e = 1e-3;
  const std::vector<double> sigmas = {1e-3, 2e-3}, rates = {1e-3, 1e-2};
  const auto curves = fixed_stress_curves(grid_points(sigmas, rates, phi_loglinear, sxy_powerlaw, e));
  const double pa = phi_loglinear(1e-3, 1e-3), pb = phi_loglinear(1e-2, 1e-3);
  const double target = pa + 0.25 * (pb - pa);
  const auto rec = reconstruct_fixed_volume(curves, {target});
  ASSERT_FALSE(rec[0].points.empty());
  const ReconstructedPoint& p = rec[0].points[0];
  ASSERT_DOUBLE_EQ(p.set_sigma_yy, 1e-3);
  const double sig_t = std::hypot(0.75 * e, 0.25 * e) / std::fabs(pb - pa);
  EXPECT_NEAR(p.shear_rate.stderr_ / p.shear_rate.mean, std::log(10.0) * sig_t, 1e-12);
  EXPECT_NEAR(p.sigma_xy.stderr_ / p.sigma_xy.mean, 0.1 * std::log(10.0) * sig_t, 1e-12);
}

TEST(Reconstruction, ConvergesAtSecondOrderForACurvedModel) {
  // phi = 0.62 - 0.08 sqrt(I) + 2 Sigma_yy: fixed-phi rate in closed form.
  auto phi = [](double g, double s) { return 0.62 - 0.08 * std::sqrt(g / std::sqrt(s)) + 2.0 * s; };
  auto exact = [](double target, double s) {
    const double r = (0.62 + 2.0 * s - target) / 0.08;
    return r * r * std::sqrt(s);
  };
  auto worst_error = [&](int n) {
    const auto curves = fixed_stress_curves(grid_points({1e-3, 4e-3}, log_grid(1e-4, 1e-2, n), phi, sxy_powerlaw));
    double worst = 0;
    for (const FixedVolumeCurve& c : reconstruct_fixed_volume(curves, {0.59, 0.6, 0.61}))
      for (const ReconstructedPoint& p : on_curves(c))
        worst = std::max(worst, std::fabs(std::log(p.shear_rate.mean / exact(c.phi, p.set_sigma_yy))));
    return worst;
  };
  const double coarse = worst_error(9), fine = worst_error(17);
  EXPECT_GT(coarse, 1e-5);  // not exact: the test measures convergence
  EXPECT_LT(fine, coarse / 3.0) << "halving the spacing should cut the error about four times";
}

namespace {
// An S-shaped case: phi = phi0 - a ln gdot + g(ln Sigma_yy) with g non-monotonic, so at fixed phi
// ln gdot = (phi0 - phi + g) / a goes up, down and up again with Sigma_yy; dphi/dI|gdot > 0 where g' < 0.
double g_bump(double ls) { return 0.01 * std::sin(3.0 * (ls - std::log(1e-3))); }
double phi_s(double g, double s) { return 0.60 - 0.01 * std::log(g / 1e-3) + g_bump(std::log(s)); }
}  // namespace

TEST(Reconstruction, SShapedFixedVolumeCurveHasThreeBranchesAtOneRate) {
  const std::vector<double> sigmas = log_grid(1e-3, 1e-2, 13), rates = log_grid(1e-5, 1e-1, 30);
  const auto curves = fixed_stress_curves(grid_points(sigmas, rates, phi_s, sxy_powerlaw));
  const auto rec = reconstruct_fixed_volume(curves, {0.6});
  const FixedVolumeCurve& c = rec[0];
  ASSERT_EQ(on_curves(c).size(), sigmas.size());
  int down = 0;
  for (std::size_t k = 1; k < c.points.size(); ++k) down += c.points[k].shear_rate.mean < c.points[k - 1].shear_rate.mean;
  EXPECT_GT(down, 0) << "the rate must fall somewhere along increasing Sigma_yy (dSigma_yy/dgdot|phi < 0)";
  // A rate between the turning points meets the curve three times.
  double lo = INFINITY, hi = 0;
  for (const ReconstructedPoint& p : c.points) {
    lo = std::min(lo, p.shear_rate.mean);
    hi = std::max(hi, p.shear_rate.mean);
  }
  std::size_t most = 0;
  for (double g : log_grid(lo * 1.01, hi * 0.99, 50)) most = std::max(most, evaluate_at_rate(c, g).size());
  EXPECT_EQ(most, 3u);
  // At a rate between the turning points phi is not monotonic in Sigma_yy: the fixed-rate line
  // crosses the target more than once, and says so.
  int flagged = 0;
  for (const ReconstructedPoint& p : c.points) flagged += p.along == ReconstructedPoint::Along::shear_rate && p.multiple_crossings;
  EXPECT_GE(flagged, 3);
}

TEST(Reconstruction, FixedRateCrossingsFollowACurvedFlowCurve) {
  // phi linear in the shear rate (curved in ln gdot) and in ln Sigma_yy, mu a function of the
  // rate alone: at fixed phi, ln(Sigma_yy / 1e-3) = (phi - 0.6 + 20 gdot) / 0.01, convex in ln gdot.
  // On three curves a factor 2.5 apart the crossings along the curves alone give a straight
  // ln-ln line between gdot = 5e-5 and 5e-4; the fixed-rate crossings are exact at the rates sampled.
  auto phi = [](double g, double s) { return 0.60 - 20.0 * g + 0.01 * std::log(s / 1e-3); };
  auto mu = [](double g) { return 0.37 + 0.5 * std::sqrt(g); };
  auto sxy = [&](double g, double s) { return mu(g) * s; };
  auto exact_sigma = [](double target, double g) { return 1e-3 * std::exp((target - 0.6 + 20.0 * g) / 0.01); };
  const std::vector<double> rates = log_grid(1e-5, 1e-2, 10);
  const auto curves = fixed_stress_curves(grid_points({1e-3, 2.5e-3, 6.3e-3}, rates, phi, sxy));
  const double target = 0.599;
  const FixedVolumeCurve c = reconstruct_fixed_volume(curves, {target})[0];
  ASSERT_EQ(on_curves(c).size(), 3u);
  int at_rates = 0;
  for (const ReconstructedPoint& p : c.points) {
    if (p.along != ReconstructedPoint::Along::shear_rate) continue;
    ++at_rates;
    const double g = p.shear_rate.mean, s = exact_sigma(target, g);
    EXPECT_NEAR(p.set_sigma_yy / s, 1.0, 1e-10) << "rate " << g;
    EXPECT_NEAR(p.sigma_yy.mean / s, 1.0, 1e-10) << "rate " << g;
    EXPECT_NEAR(p.sigma_xy.mean / sxy(g, s), 1.0, 1e-10) << "rate " << g;
    EXPECT_FALSE(p.multiple_crossings);
  }
  EXPECT_EQ(at_rates, 3);  // 1e-4, 2.15e-4, 4.64e-4, between the first two curves; none between the last two
  // The flow curve evaluated at a sampled rate inside the first cell: the exact value, where
  // the crossings along the curves alone are off by more than 20 %.
  const double g = rates[4];  // 2.15e-4
  const std::vector<CurveValue> v = evaluate_at_rate(c, g);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_NEAR(v[0].sigma_yy.mean / exact_sigma(target, g), 1.0, 1e-10);
  FixedVolumeCurve coarse{target, on_curves(c)};
  const std::vector<CurveValue> w = evaluate_at_rate(coarse, g);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_GT(w[0].sigma_yy.mean / exact_sigma(target, g), 1.2);
}

TEST(Reconstruction, DirectFixedVolumePointsAgreeWithTheModel) {
  const std::vector<double> sigmas = {1e-3, 2e-3, 4e-3}, rates = log_grid(1e-4, 1e-2, 5);
  const auto curves = fixed_stress_curves(grid_points(sigmas, rates, phi_loglinear, sxy_powerlaw, 1e-4, 0.01));
  // Direct runs: at phi = 0.6 the model's fixed-phi curve is Sigma_yy(gdot) = 1e-3 (gdot/1e-3)^(kA/kB).
  std::vector<StatePoint> direct;
  for (double g : {1.5e-3, 2.2e-3, 0.5}) {
    StatePoint p;
    p.protocol = "fixed_volume";
    p.set_phi = 0.6;
    p.set_shear_rate = g;
    const double s = 1e-3 * std::pow(g / 1e-3, kA / kB);
    p.sigma_yy = {s, 0.01 * s};
    p.sigma_xy = {sxy_powerlaw(g, s), 0.01 * sxy_powerlaw(g, s)};
    direct.push_back(p);
  }
  const auto cmp = compare_with_direct(curves, direct);
  ASSERT_EQ(cmp.size(), 3u);
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(cmp[k].reconstructed.size(), 1u) << "rate " << direct[k].set_shear_rate;
    EXPECT_NEAR(cmp[k].reconstructed[0].sigma_yy.mean / direct[k].sigma_yy.mean, 1.0, 1e-9);
    EXPECT_NEAR(cmp[k].reconstructed[0].sigma_xy.mean / direct[k].sigma_xy.mean, 1.0, 1e-9);
    EXPECT_NEAR(cmp[k].z_sigma_xy[0], 0.0, 1e-6);
    EXPECT_GT(cmp[k].reconstructed[0].sigma_xy.stderr_, 0.0);
  }
  EXPECT_TRUE(cmp[2].reconstructed.empty()) << "0.5 is beyond the reconstructed range";
  // A direct point off the curve by 10 %: many standard errors.
  direct[0].sigma_xy.mean *= 1.1;
  EXPECT_GT(compare_with_direct(curves, {direct[0]})[0].z_sigma_xy[0], 3.0);
}

TEST(Reconstruction, DefaultTargetsLieWhereTwoCurvesReach) {
  const auto curves = fixed_stress_curves(grid_points({1e-3, 4e-3}, log_grid(1e-4, 1e-2, 5), phi_loglinear, sxy_powerlaw));
  const std::vector<double> t = default_phi_targets(curves, 5);
  ASSERT_EQ(t.size(), 5u);
  for (double phi : t) EXPECT_EQ(on_curves(reconstruct_fixed_volume(curves, {phi})[0]).size(), 2u) << phi;
}

TEST(Slopes, FiniteDifferencesAndTheirErrors) {
  const std::vector<Value> x = {{1, 0}, {2, 0}, {4, 0}}, y = {{3, 0.1}, {5, 0.1}, {9, 0.2}};
  const std::vector<Slope> s = finite_difference_slopes(x, y);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_DOUBLE_EQ(s[0].slope.mean, 2.0);
  EXPECT_DOUBLE_EQ(s[1].slope.mean, 2.0);
  EXPECT_NEAR(s[0].slope.stderr_, std::hypot(0.1, 0.1) / 1.0, 1e-15);
  EXPECT_NEAR(s[1].slope.stderr_, std::hypot(0.1, 0.2) / 2.0, 1e-15);
  EXPECT_NEAR(s[1].x_mid, std::sqrt(8.0), 1e-15);
  EXPECT_TRUE(s[0].significant);
  // An error in x adds slope x that error.
  const std::vector<Slope> sx = finite_difference_slopes({{1, 0.1}, {2, 0}}, {{3, 0}, {5, 0}});
  EXPECT_NEAR(sx[0].slope.stderr_, 2.0 * 0.1, 1e-15);
}

TEST(Slopes, HolmAdjustmentAndOneSidedPValues) {
  // Holm (1979): sorted 0.005, 0.01, 0.03, 0.04 -> 4 x 0.005, 3 x 0.01, 2 x 0.03, max(0.06, 0.04).
  const std::vector<double> adj = holm_adjust({0.01, 0.04, 0.03, 0.005});
  ASSERT_EQ(adj.size(), 4u);
  EXPECT_NEAR(adj[0], 0.03, 1e-15);
  EXPECT_NEAR(adj[1], 0.06, 1e-15);
  EXPECT_NEAR(adj[2], 0.06, 1e-15);
  EXPECT_NEAR(adj[3], 0.02, 1e-15);
  EXPECT_EQ(holm_adjust({0.5, 0.9})[1], 1.0);  // capped at 1
  // 1 - Phi(2) = 0.02275, 1 - Phi(2.6) = 0.004661 (tables); the other sign is the complement.
  EXPECT_NEAR(one_sided_p({-2.0, 1.0}, -1), 0.0227501, 1e-6);
  EXPECT_NEAR(one_sided_p({-2.6, 1.0}, -1), 0.0046612, 1e-6);
  EXPECT_NEAR(one_sided_p({-2.6, 1.0}, +1), 1 - 0.0046612, 1e-6);
  EXPECT_EQ(one_sided_p({-1.0, 0.0}, -1), 0.0);  // exact slopes
  EXPECT_EQ(one_sided_p({-1.0, 0.0}, +1), 1.0);
  EXPECT_EQ(one_sided_p({-1.0, NAN}, -1), 1.0);  // no error, no evidence
}

// Flat mu on four Sigma_yy curves of 11 rates (40 intervals in all), with a step down between
// points 5 and 6 of some curves: dips[sigma] = the step in standard errors of the slope, with mu's
// standard error 1e-3 at every point; the errors stored are e (NaN: unknown).
std::vector<StatePoint> flat_mu_with_dips(const std::map<double, double>& dips, double e = 1e-3) {
  const double step = std::hypot(1e-3, 1e-3);
  std::vector<StatePoint> points;
  const std::vector<double> rates = log_grid(1e-5, 1e-3, 11);
  for (const double sigma : {1e-3, 2e-3, 4e-3, 8e-3})
    for (std::size_t k = 0; k < rates.size(); ++k) {
      StatePoint p;
      p.protocol = "fixed_normal_stress";
      p.set_sigma_yy = sigma;
      p.set_shear_rate = rates[k];
      p.realisations = 3;
      p.shear_rate = {rates[k], 0};
      p.sigma_yy = {sigma, 0};
      p.inertial_number = {rates[k] / std::sqrt(sigma), 0};
      p.phi = {0.6 - 0.01 * std::log10(rates[k] / 1e-5), 1e-5};
      const auto d = dips.find(sigma);
      const double mu = 0.37 - (d != dips.end() && k >= 6 ? d->second * step : 0.0);
      p.mu = {mu, e};
      p.sigma_xy = {mu * sigma, e * sigma};
      points.push_back(p);
    }
  return points;
}

// The pink windows (dmu/dI < 0) by Sigma_yy.
std::map<double, Window> pink_windows(const std::vector<StatePoint>& points) {
  const SlopeAnalysis a = analyse_slopes(fixed_stress_curves(points), fixed_rate_lines(points));
  std::map<double, Window> out;
  for (const Window& w : a.windows) {
    if (w.derivative == "dmu_dI" && w.sign == -1) {
      EXPECT_TRUE(out.emplace(w.family_value, w).second);
    }
  }
  return out;
}

TEST(Slopes, ALoneTwoSigmaIntervalAmongManyDoesNotHoldFamilyWise) {
  const double p26 = 0.0046612;  // 1 - Phi(2.6)
  // One dip of 2.6 sigma: beyond 2 sigma by itself, Holm p = 40 x 0.0047 = 0.19 (the flat
  // curves' slopes are exactly 0: no sign, no window).
  std::map<double, Window> w = pink_windows(flat_mu_with_dips({{2e-3, 2.6}}));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w.at(2e-3).tested, 40);
  EXPECT_EQ(w.at(2e-3).significant_intervals, 1);
  EXPECT_NEAR(w.at(2e-3).holm_p, 40 * p26, 1e-4);
  // With a 10-sigma dip on another curve, that one holds, and Holm's step-down gives the
  // 2.6-sigma one 39 x p: each window gets its own intervals' adjusted p, not its family's best.
  w = pink_windows(flat_mu_with_dips({{2e-3, 2.6}, {8e-3, 10.0}}));
  ASSERT_EQ(w.size(), 2u);
  EXPECT_LT(w.at(8e-3).holm_p, 1e-10);
  EXPECT_NEAR(w.at(2e-3).holm_p, 39 * p26, 1e-4);
  // Unknown errors (NaN: one realisation under the scatter rule) are no evidence, not exactness.
  w = pink_windows(flat_mu_with_dips({{2e-3, 2.6}}, NAN));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w.at(2e-3).significant_intervals, 0);
  EXPECT_EQ(w.at(2e-3).holm_p, 1.0);
}

TEST(Slopes, WindowsWhereMuFallsWithI) {
  // mu(I) with a minimum at I = 0.01 on each curve: dmu/dI < 0 below it only.
  const std::vector<double> rates = log_grid(1e-5, 1e-2, 10);
  auto phi = [](double g, double s) { return phi_loglinear(g, s); };
  auto sxy = [](double g, double s) {
    const double I = g / std::sqrt(s);
    return s * (0.3 + 0.02 * std::pow(std::log(I / 0.01), 2));
  };
  const auto points = grid_points({1e-3, 4e-3}, rates, phi, sxy, 1e-4, 1e-3);
  const SlopeAnalysis a = analyse_slopes(fixed_stress_curves(points), fixed_rate_lines(points));
  int pink = 0;
  for (const Window& w : a.windows) {
    if (w.derivative != "dmu_dI") continue;
    ++pink;
    EXPECT_EQ(w.sign, -1);
    EXPECT_LT(w.x_lo, 0.001);
    // It ends within one grid step (a factor 2.15 in I) of the minimum.
    EXPECT_GT(w.x_hi, 0.01 / 2.2);
    EXPECT_LT(w.x_hi, 0.01 * 2.2);
    EXPECT_GE(w.significant_intervals, 1);
    EXPECT_LT(w.holm_p, 0.05) << "a real minimum holds family-wise";
  }
  EXPECT_EQ(pink, 2) << "one window per Sigma_yy curve";
  // phi falls with I at fixed Sigma_yy everywhere, and with I at fixed rate (compression) too.
  for (const Window& w : a.windows) {
    if (w.derivative == "dphi_dI") {
      EXPECT_EQ(w.sign, -1) << w.family;
    }
  }
}

TEST(Slopes, WetPointsAreAnalysedAgainstJ) {
  // The same mu minimum placed at J = eta gdot / Sigma = 0.01 (eta = 0.1): the windows are in J.
  const double eta = 0.1;
  const std::vector<double> rates = log_grid(1e-5, 1e-2, 10);
  auto phi = [](double g, double s) { return phi_loglinear(g, s); };
  auto sxy = [eta](double g, double s) { return s * (0.3 + 0.02 * std::pow(std::log(eta * g / s / 0.01), 2)); };
  auto points = grid_points({1e-3, 4e-3}, rates, phi, sxy, 1e-4, 1e-3);
  EXPECT_EQ(rate_number_of(points), RateNumber::I) << "no viscous numbers: dry";
  for (StatePoint& p : points) p.viscous_number = {eta * p.set_shear_rate / p.set_sigma_yy, 0};
  EXPECT_EQ(rate_number_of(points), RateNumber::J);
  const SlopeAnalysis a = analyse_slopes(fixed_stress_curves(points), fixed_rate_lines(points), RateNumber::J);
  int pink = 0;
  for (const Window& w : a.windows) {
    EXPECT_EQ(w.derivative.back(), 'J') << w.derivative;
    if (w.derivative != "dmu_dJ") continue;
    ++pink;
    EXPECT_LE(w.x_lo, 1.0001e-3);  // the lowest J of the curves: 1e-3 and 2.5e-4
    EXPECT_GT(w.x_hi, 0.01 / 2.2);
    EXPECT_LT(w.x_hi, 0.01 * 2.2);
  }
  EXPECT_EQ(pink, 2);
  // One point without J (a dry run mixed in): back to I.
  points.front().viscous_number = {NAN, NAN};
  EXPECT_EQ(rate_number_of(points), RateNumber::I);
}

TEST(Slopes, IdentityHoldsExactlyForTheLogLinearModel) {
  const auto curves = fixed_stress_curves(grid_points({1e-3, 2e-3, 4e-3}, log_grid(1e-4, 1e-2, 5), phi_loglinear,
                                                      sxy_powerlaw, 1e-4));
  const std::vector<IdentityCheck> c = check_slope_identity(curves, {0.59, 0.595, 0.6, 0.605});
  ASSERT_GE(c.size(), 4u);
  for (const IdentityCheck& k : c) {
    // dln Sigma / dln gdot |phi = kA / kB, so dSigma/dgdot = (kA/kB) Sigma / gdot at the midpoint.
    const double exact = kA / kB * k.sigma_yy_mid / k.shear_rate_mid;
    EXPECT_NEAR(k.predicted.mean / exact, 1.0, 1e-9);
    EXPECT_NEAR(k.reconstructed.mean / exact, 1.0, 1e-9);
    EXPECT_TRUE(k.same_sign);
    EXPECT_LT(k.dphi_dI_at_sigma.mean, 0.0);
    EXPECT_LT(k.dphi_dI_at_rate.mean, 0.0);
    EXPECT_GT(k.predicted.stderr_, 0.0);
    EXPECT_TRUE(std::isfinite(k.predicted.stderr_));
  }
}

TEST(Slopes, IdentityFindsTheNegativeSlopeOfAnSShapedCurve) {
  const std::vector<double> sigmas = log_grid(1e-3, 1e-2, 13);
  const auto points = grid_points(sigmas, log_grid(1e-5, 1e-1, 30), phi_s, sxy_powerlaw, 1e-6);
  const auto curves = fixed_stress_curves(points);
  const std::vector<IdentityCheck> c = check_slope_identity(curves, {0.6});
  ASSERT_GE(c.size(), 8u);
  int negative = 0, agree = 0;
  for (const IdentityCheck& k : c) {
    negative += k.reconstructed.mean < 0;
    agree += k.same_sign;
    if (k.reconstructed.mean < 0) {
      EXPECT_GT(k.dphi_dI_at_rate.mean, 0.0) << "negative slope needs dphi/dI|gdot > 0";
    }
  }
  EXPECT_GT(negative, 0);
  EXPECT_GE(agree, static_cast<int>(c.size()) - 2) << "the sign may differ only next to a turning point";
  int across = 0;
  for (const IdentityCheck& k : c) {
    if (k.same_cell) {
      EXPECT_NEAR(k.predicted.mean, k.reconstructed.mean, 1e-9 * std::fabs(k.reconstructed.mean));
    }
    across += !k.same_cell;
  }
  EXPECT_GT(across, 0) << "some segments must span cells, or the check compares a quantity with itself";
  // The green window: dphi/dI > 0 along fixed-rate lines.
  const SlopeAnalysis a = analyse_slopes(curves, fixed_rate_lines(points));
  int green = 0;
  for (const Window& w : a.windows) green += w.derivative == "dphi_dI" && w.family == "shear_rate" && w.sign > 0;
  EXPECT_GT(green, 0);
}
