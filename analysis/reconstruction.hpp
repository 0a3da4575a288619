#pragma once
// Fixed-volume constitutive curves reconstructed from fixed-normal-stress data (MODEL.md §9,
// paper Fig. 1g,h). Along each fixed-Sigma_yy curve phi falls with the shear rate; the point
// of a given phi on it is found by piecewise-linear interpolation of phi against ln(shear
// rate) between the two bracketing state points, and Sigma_xy there by linear interpolation
// of ln Sigma_xy at the same fraction (the measured Sigma_yy linearly). Connecting the points
// of equal phi across the curves gives Sigma_xy(gdot_d) and Sigma_yy(gdot_d) at fixed phi,
// ordered by Sigma_yy (the curve may be S-shaped in gdot_d, so Sigma_yy is its parameter).
// Errors are propagated to first order from the standard errors of the bracketing points.
// A curve on which phi is not monotonic in the bracket region can cross phi more than once:
// every crossing is returned (flagged).
#include <optional>
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"

namespace grains::analysis {

struct ReconstructedPoint {
  double set_sigma_yy = 0;       // the fixed-Sigma_yy curve it comes from
  Value shear_rate;              // gdot_d where that curve has the target phi
  Value sigma_xy, sigma_yy, mu;  // interpolated there
  double inertial_number = 0;    // shear_rate / sqrt(sigma_yy)
  int segment = 0;               // index of the lower bracketing point on its curve
  bool multiple_crossings = false;  // phi crossed the target more than once on that curve
};

struct FixedVolumeCurve {
  double phi = 0;
  std::vector<ReconstructedPoint> points;  // sorted by set_sigma_yy
};

// One curve per target phi (targets no curve reaches give an empty curve).
std::vector<FixedVolumeCurve> reconstruct_fixed_volume(const std::vector<FixedStressCurve>& curves,
                                                       const std::vector<double>& phi_targets);

// Targets spanning the phi range that at least two curves cover: count values, rounded to 4
// decimals, evenly spaced.
std::vector<double> default_phi_targets(const std::vector<FixedStressCurve>& curves, int count = 6);

// A reconstructed curve evaluated at a shear rate: every branch (segment between consecutive
// reconstructed points whose shear rates bracket it), interpolated linearly in ln-ln.
struct CurveValue {
  Value sigma_xy, sigma_yy;
  double set_sigma_yy_lo = 0, set_sigma_yy_hi = 0;  // the segment's ends
};
std::vector<CurveValue> evaluate_at_rate(const FixedVolumeCurve& curve, double shear_rate);

// A direct fixed-volume state point against the reconstruction at its phi and rate.
struct DirectComparison {
  StatePoint direct;
  std::vector<CurveValue> reconstructed;  // one per branch; empty: rate outside the reconstructed range
  // Per branch: (direct - reconstructed) / combined error, for Sigma_xy and Sigma_yy.
  std::vector<double> z_sigma_xy, z_sigma_yy;
};
std::vector<DirectComparison> compare_with_direct(const std::vector<FixedStressCurve>& curves,
                                                  const std::vector<StatePoint>& fixed_volume_points);

}  // namespace grains::analysis
