#pragma once
// Rate exponents of the fixed-volume flow curves, n = d ln Sigma / d ln gdot_d at fixed phi, for
// the paper's statements (issue 15 item 5): Sigma_xy ~ gdot_d^2 (n = 2, the inertial regime) for
// phi <= 0.593 and rate independence (n = 0, quasi-static) for phi >= 0.605.
//   - local exponents between consecutive rates of one phi, errors from the two points' standard
//     errors (first order: the relative errors, in quadrature);
//   - a weighted least-squares fit of ln Sigma on ln gdot_d over the rates <= fit_max_rate (three
//     or more points), with its standard error and the reduced chi^2 of the fit (> 1 by much: the
//     points do not lie on one power law within their errors).
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"

namespace grains::analysis {

struct FlowExponent {
  double phi = 0;
  std::string quantity;  // sigma_xy | sigma_yy
  bool fit = false;      // false: a local exponent between two consecutive rates
  double rate_lo = 0, rate_hi = 0;
  int points = 0;
  Value exponent;
  double chi2_per_dof = NAN;  // fits over three or more points
};

// From the fixed-volume state points (others are ignored), by phi then quantity then rate.
std::vector<FlowExponent> flow_exponents(const std::vector<StatePoint>& points, double fit_max_rate);

}  // namespace grains::analysis
