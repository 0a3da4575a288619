#pragma once
// Slope windows (MODEL.md §9, the paper's pink and green boxes): finite-difference slopes
// between consecutive state points of a curve, with errors from the points' standard errors
// (both coordinates, first order), and the windows of I where a slope has a given sign:
//   d mu / d I   at fixed Sigma_yy  < 0  -> gradient banding expected (pink)
//   d phi / d I  at fixed Sigma_yy       (dilation with rate: < 0 in the paper)
//   d phi / d I  at fixed gdot_d    > 0  -> with the former < 0, S-shaped fixed-V curves (green)
// and the check of dSigma_yy/dgdot|_phi = (2 Sigma_yy / gdot)(dphi/dI|_Sigma)/(dphi/dI|_gdot)
// against the slopes of the reconstructed fixed-volume curves.
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"
#include "analysis/reconstruction.hpp"

namespace grains::analysis {

struct Slope {
  double x_lo = 0, x_hi = 0;  // the interval (consecutive points' x)
  double x_mid = 0;           // geometric midpoint (x > 0) or arithmetic
  Value slope;
  int sign = 0;               // of the mean: -1, 0, +1
  bool significant = false;   // |slope| > 2 stderr
};

// Points (x, y) with errors, in the order given (sorted by x by the caller; x must increase).
std::vector<Slope> finite_difference_slopes(const std::vector<Value>& x, const std::vector<Value>& y);

struct Window {
  std::string family;   // "sigma_yy" (fixed Sigma_yy curve) or "shear_rate" (fixed rate line)
  double family_value = 0;
  std::string derivative;  // "dmu_dI", "dphi_dI" ...
  int sign = 0;
  double x_lo = 0, x_hi = 0;  // range of I (or J) covered by consecutive intervals of that sign
  int intervals = 0;
  int significant_intervals = 0;  // of them, with |slope| > 2 stderr
  // The family-wise evidence, with every interval tested counted (look-elsewhere): the smallest
  // Holm-adjusted one-sided p-value of the window's intervals, in the family of all intervals of
  // this derivative at this kind of fixed quantity (every curve's), tested for this sign. The
  // window holds at family-wise error 5% when holm_p < 0.05. Each sign is its own family (does
  // a window of this sign exist?). 1 when its intervals' errors are unknown (NaN).
  double holm_p = 1;
  int tested = 0;  // the size of that family
};
// One-sided p-value of "the slope has the sign `sign`" against a slope of zero: 1 - Phi(sign *
// mean / stderr), Gaussian errors. An exact slope (stderr 0) gives 0 or 1; an unknown error
// (NaN), 1.
double one_sided_p(const Value& slope, int sign);
// Holm's step-down adjustment of p-values (family-wise error under any dependence between the
// tests, as between neighbouring intervals sharing a point): sorted ascending, p_(j) x (m - j + 1),
// made monotone and capped at 1; returned in the order given.
std::vector<double> holm_adjust(const std::vector<double>& p);
// Maximal runs of consecutive intervals whose slope has the sign `sign`.
std::vector<Window> sign_windows(const std::vector<Slope>& slopes, int sign, const std::string& family,
                                 double family_value, const std::string& derivative);

struct SlopeSet {  // one curve's slopes of one derivative
  std::string family;
  double family_value = 0;
  std::string derivative;
  std::vector<Slope> slopes;
};

struct SlopeAnalysis {
  std::vector<SlopeSet> sets;     // dmu_dI and dphi_dI per Sigma_yy, dphi_dI per shear rate
  std::vector<Window> windows;    // dmu_dI|Sigma < 0, dphi_dI|Sigma < 0 and > 0, dphi_dI|gdot > 0 and < 0,
                                  // each with its family-wise holm_p
};
// Against I (dry; derivatives "dmu_dI", "dphi_dI") or J (wet: "dmu_dJ", "dphi_dJ"; at fixed
// Sigma_yy and at fixed rate both numbers are monotonic in each other, so the signs and the
// state points of each window are the same, only the x values differ).
SlopeAnalysis analyse_slopes(const std::vector<FixedStressCurve>& curves, const std::vector<FixedRateLine>& lines,
                             RateNumber x = RateNumber::I);

// The identity check on a rectangular (Sigma_yy x gdot_d) grid of fixed-Sigma_yy points: for
// each reconstructed fixed-phi segment between two consecutive Sigma_yy curves, its slope
// dSigma_yy/dgdot against the prediction from the partial derivatives of phi at the segment
// midpoint (bilinear in ln gdot, ln Sigma_yy in the grid cell there). Errors by Monte Carlo over
// the phi errors of the grid (mc draws, fixed seed).
struct IdentityCheck {
  double phi = 0;
  double set_sigma_yy_lo = 0, set_sigma_yy_hi = 0;
  double shear_rate_mid = 0, sigma_yy_mid = 0, inertial_number_mid = 0;
  Value dphi_dI_at_sigma, dphi_dI_at_rate;  // partial derivatives at the midpoint
  Value predicted;      // (2 Sigma_yy / gdot)(dphi/dI|_Sigma)/(dphi/dI|_gdot)
  Value reconstructed;  // Delta Sigma_yy / Delta gdot of the reconstructed segment
  bool same_sign = false;
  // Both crossings and the midpoint in one grid cell: then the bilinear prediction equals the
  // reconstructed secant identically (the identity is exact for the bilinear interpolant), so
  // only rows with same_cell = false test the data beyond the reconstruction itself.
  bool same_cell = false;
};
std::vector<IdentityCheck> check_slope_identity(const std::vector<FixedStressCurve>& curves,
                                                const std::vector<double>& phi_targets, int mc = 400,
                                                unsigned long seed = 1);

}  // namespace grains::analysis
