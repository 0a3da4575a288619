#pragma once
// The paper's constitutive data as the analysis sees it: ensemble-averaged state points of
// fixed-normal-stress runs, grouped into curves at fixed Sigma_yy (increasing shear rate) and
// lines at fixed shear rate (across Sigma_yy), and direct fixed-volume points. Wet campaigns
// (lubricated scenes) carry the viscous number J as well, and their curves are mu(J), phi(J).
#include <cmath>
#include <string>
#include <vector>

namespace grains::analysis {

// A mean and its standard error (NaN when unknown).
struct Value {
  double mean = 0, stderr_ = 0;
};

// One state point of a fixed-normal-stress run (imposed Sigma_yy and shear rate) or of a
// fixed-volume run (imposed phi and shear rate), averaged over its realisations.
struct StatePoint {
  std::string state_point_id;
  std::string protocol;  // fixed_normal_stress | fixed_volume | fixed_shear_stress
  double set_sigma_yy = 0, set_shear_rate = 0, set_phi = 0, set_sigma_xy = 0;
  int realisations = 0;
  std::vector<std::string> job_ids;
  Value mu, inertial_number, phi, sigma_xy, sigma_yy, shear_rate, z;
  // Wet (lubricated) runs: the viscous number J = gdot_w / Sigma_yy; NaN for dry ones.
  Value viscous_number{NAN, NAN};
};

// The dimensionless rate the constitutive curves are drawn against: I for dry runs, J for wet.
enum class RateNumber { I, J };
// J when every fixed-normal-stress point has a viscous number (a wet campaign), else I.
RateNumber rate_number_of(const std::vector<StatePoint>& points);
const char* rate_number_name(RateNumber x);  // "I" or "J"
inline const Value& rate_of(const StatePoint& p, RateNumber x) {
  return x == RateNumber::J ? p.viscous_number : p.inertial_number;
}

// State points of one imposed Sigma_yy, sorted by shear rate.
struct FixedStressCurve {
  double sigma_yy = 0;
  std::vector<StatePoint> points;
};

// Groups fixed-normal-stress points by their set point (relative tolerance 1e-6), each curve
// sorted by shear rate, curves by Sigma_yy.
std::vector<FixedStressCurve> fixed_stress_curves(const std::vector<StatePoint>& points);

// Lines of one imposed shear rate across Sigma_yy (the paper's purple line), each sorted by I.
struct FixedRateLine {
  double shear_rate = 0;
  std::vector<StatePoint> points;
};
std::vector<FixedRateLine> fixed_rate_lines(const std::vector<StatePoint>& points);

}  // namespace grains::analysis
