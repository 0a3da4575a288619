#pragma once
// Fixed-volume constitutive curves reconstructed from fixed-normal-stress data (MODEL.md §9,
// paper Fig. 1g,h): the contour of equal phi in the (ln gdot_d, ln Sigma_yy) plane of the
// state-point grid. The contour is found where it crosses the grid's edges, of two kinds:
// - along a fixed-Sigma_yy curve (phi falls with the shear rate), between two consecutive
//   state points: phi piecewise linear in ln(shear rate); the paper's "points of equal phi";
// - along a fixed shear rate that two consecutive curves both sampled, between those curves:
//   phi piecewise linear in ln(set Sigma_yy). Without these crossings a contour that meets two
//   curves a decade apart in rate is a straight ln-ln line in between, which misses the
//   curvature of a flow curve turning from rate independence to a power law (docs/analysis.md);
//   at a sampled rate they use both curves' data there.
// At either kind, Sigma_xy and mu are interpolated linearly in ln at the same fraction, the
// measured Sigma_yy linearly in ln. Connecting the crossings in their order along the contour
// gives Sigma_xy(gdot_d) and Sigma_yy(gdot_d) at fixed phi: curve by curve in Sigma_yy, and
// between two curves from the lower one's crossing toward the upper one's in the rate. The
// curve may be S-shaped in gdot_d (Sigma_yy is its parameter across the curves); inside a strip
// between two curves the order follows the rate, which also holds where the contour runs
// nearly parallel to the curves (rate independence, phi flat along them).
// Errors are propagated to first order from the standard errors of the bracketing points.
// A curve or rate line on which phi is not monotonic can cross phi more than once: every
// crossing is returned (flagged).
#include <optional>
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"

namespace grains::analysis {

struct ReconstructedPoint {
  // The grid edge the contour crosses: a fixed-Sigma_yy curve between two shear rates, or a
  // fixed shear rate between two consecutive curves.
  enum class Along { sigma_yy, shear_rate };
  Along along = Along::sigma_yy;
  double set_sigma_yy = 0;       // the curve it lies on; on a fixed-rate edge, interpolated in ln
  Value shear_rate;              // gdot_d where that curve has the target phi
  Value sigma_xy, sigma_yy, mu;  // interpolated there
  double inertial_number = 0;    // shear_rate / sqrt(sigma_yy)
  int segment = 0;               // index of the lower bracketing point on its curve, or of the lower curve
  bool multiple_crossings = false;  // phi crossed the target more than once on that curve or rate line
};

struct FixedVolumeCurve {
  double phi = 0;
  std::vector<ReconstructedPoint> points;  // both kinds, in their order along the contour
};

const char* along_name(ReconstructedPoint::Along a);  // "sigma_yy" or "shear_rate"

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
