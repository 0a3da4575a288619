// Rate exponents of fixed-volume flow curves (analysis/flow_exponents): exact power laws give
// their exponent locally and in the fit with chi^2 = 0, errors propagate as first order says, a
// curved flow curve fails the single power law by its chi^2, and other protocols are ignored.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "analysis/flow_exponents.hpp"

namespace grains::analysis {
namespace {

StatePoint fixed_volume(double phi, double rate, double sxy, double syy, double rel_err = 0.01) {
  StatePoint p;
  p.protocol = "fixed_volume";
  p.set_phi = phi;
  p.set_shear_rate = rate;
  p.sigma_xy = {sxy, rel_err * sxy};
  p.sigma_yy = {syy, rel_err * syy};
  p.realisations = 1;
  return p;
}

TEST(FlowExponents, PowerLawsGiveTheirExponentWithFirstOrderErrors) {
  std::vector<StatePoint> pts;
  for (double g : {4e-5, 1e-4, 4e-4, 1e-3}) {
    pts.push_back(fixed_volume(0.59, g, 1e-3 * std::pow(g / 1e-4, 2), 2e-3 * std::pow(g / 1e-4, 1.5)));  // inertial
    pts.push_back(fixed_volume(0.605, g, 1.5e-3, 4e-3));                                              // quasi-static
  }
  StatePoint other = fixed_volume(0.59, 2e-4, 1.0, 1.0);
  other.protocol = "fixed_normal_stress";  // not a fixed-volume curve: ignored
  pts.push_back(other);
  pts.push_back(fixed_volume(0.6, 1e-4, 1e-3, 1e-3));  // one rate: no exponent

  const std::vector<FlowExponent> ex = flow_exponents(pts, 4e-4);
  int local = 0, fits = 0;
  for (const FlowExponent& e : ex) {
    EXPECT_NE(e.phi, 0.6);
    const double want = e.phi == 0.59 ? (e.quantity == "sigma_xy" ? 2.0 : 1.5) : 0.0;
    EXPECT_NEAR(e.exponent.mean, want, 1e-9) << e.phi << " " << e.quantity;
    if (e.fit) {
      ++fits;
      EXPECT_EQ(e.points, 3);  // 4e-5, 1e-4, 4e-4: the rates <= 4e-4
      EXPECT_EQ(e.rate_lo, 4e-5);
      EXPECT_EQ(e.rate_hi, 4e-4);
      EXPECT_NEAR(e.chi2_per_dof, 0.0, 1e-12);
      EXPECT_GT(e.exponent.stderr_, 0.0);
      EXPECT_LT(e.exponent.stderr_, 0.01 * std::sqrt(2.0) / std::log(10.0));  // three points beat one interval
    } else {
      ++local;
      // sqrt(0.01^2 + 0.01^2) / ln(rate_hi / rate_lo)
      EXPECT_NEAR(e.exponent.stderr_, 0.01 * std::sqrt(2.0) / std::log(e.rate_hi / e.rate_lo), 1e-12);
    }
  }
  EXPECT_EQ(local, 2 * 2 * 3);  // two phi, two quantities, three intervals
  EXPECT_EQ(fits, 2 * 2);
}

TEST(FlowExponents, ACurvedFlowCurveFailsASinglePowerLawByItsChiSquare) {
  // ln Sigma quadratic in ln gdot (the local exponent falls from ~2.4 to ~1.6, as fig1's phi = 0.59
  // seed 1 does): the fit's exponent is in between and chi^2 per dof is far above 1.
  std::vector<StatePoint> pts;
  for (double g : {4e-5, 1e-4, 4e-4}) {
    const double x = std::log(g / 1e-4);
    pts.push_back(fixed_volume(0.59, g, 1e-4 * std::exp(2.0 * x - 0.3 * x * x), 1e-3));
  }
  const std::vector<FlowExponent> ex = flow_exponents(pts, 1.0);
  const auto fit = std::find_if(ex.begin(), ex.end(), [](const FlowExponent& e) { return e.fit && e.quantity == "sigma_xy"; });
  ASSERT_NE(fit, ex.end());
  EXPECT_GT(fit->exponent.mean, 1.6);
  EXPECT_LT(fit->exponent.mean, 2.6);
  EXPECT_GT(fit->chi2_per_dof, 10.0);
}

}  // namespace
}  // namespace grains::analysis
