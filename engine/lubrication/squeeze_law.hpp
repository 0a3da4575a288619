#pragma once
// The squeeze (leading-order) lubrication law, once: F = -c(h) v_n with
//   c(h) = 6 pi eta a^2 / max(h, h_min),  a = r_i r_j / (r_i + r_j)
// (MODEL.md; Ness & Fielding's form). The pair kernels take the prefactor 6 pi eta, the
// coefficient and the explicit stability limits use the whole law; all read it from here, in the
// same order of operations, so each gives the bits it gave before.
#include <numbers>

namespace grains {

inline double squeeze_prefactor(double viscosity) { return 6.0 * std::numbers::pi * viscosity; }

inline double reduced_radius(double ri, double rj) { return ri * rj / (ri + rj); }

// c for the reduced radius a at the surface gap `gap` (already floored at h_min by the caller).
// Two equal spheres of radius r: a = 0.5 * r.
inline double squeeze_coefficient(double viscosity, double a, double gap) {
  return squeeze_prefactor(viscosity) * a * a / gap;
}

}  // namespace grains
