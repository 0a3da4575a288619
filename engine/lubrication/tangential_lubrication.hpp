#pragma once
// The optional log-order tangential and rotational lubrication of wet scenes (MODEL.md §4,
// scene key lubrication.log_terms; formulas in log_order_terms.hpp), over the same pairs as
// the squeeze term (h <= h_max, h regularised at h_min). The normal log term is part of the
// squeeze coefficient (SqueezeLubrication::coefficient).
//
// Implicit scheme: after the squeeze solve, a second backward-Euler solve on the velocities
// and spins, (M + h R_t) x' = M x + h b_t (R_t the pairs' tangential/rotational resistance,
// symmetric positive semi-definite; b_t from the Lees-Edwards velocity jumps), by conjugate
// gradients with the inverse 3x3 translation and rotation blocks of each particle as the
// preconditioner: a Lie split of the two dissipative operators, each unconditionally stable.
// Explicit scheme: the forces and torques at the current velocities, with its own stability
// limit (explicit_time_step_limit). These terms are ~100x less stiff than the squeeze term
// (L = ln(1/xi) ~ 7 against 1/xi ~ 10^3 at h_min), so the solve converges in a few iterations.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "lubrication/log_order_terms.hpp"
#include "lubrication/squeeze_lubrication.hpp"

namespace grains {

// A pair's 12 x 12 resistance R, forces and torques (F_i, F_j, T_i, T_j) = -R (v_i, v_j, w_i, w_j),
// from log_order_forces, plus `normal` times n n on the normal relative velocity (the squeeze
// coefficient, when wanted); n the unit vector from j to i.
Eigen::Matrix<double, 12, 12> pair_resistance(const LogOrderCoefficients& c, const Vec3& n, double normal = 0);

class TangentialLubrication {
 public:
  explicit TangentialLubrication(const LubricationParams& p) : p_(p) {}

  // Explicit scheme: adds the forces and torques at the current velocities; adds the virial
  // (when with_stress) and the dissipated power to stats.
  void add_forces(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list, bool with_stress,
                  LubricationStepStats& stats);

  // Implicit scheme: replaces velocities and spins by the backward-Euler solution over h; adds
  // the virial (when with_stress) and the dissipated energy (when with_stress) to stats.
  void implicit_update(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list, double h,
                       bool with_stress, LubricationStepStats& stats);

  long solves() const { return solves_; }
  long total_iterations() const { return total_iterations_; }

  // Largest explicit time step for the stiffest pair (two spheres of radius r_min at h_min):
  // 2 / (largest eigenvalue of M^-1 R) of its whole 12 x 12 resistance (squeeze, normal log
  // term, tangential and rotational terms).
  static double explicit_time_step_limit(const LubricationParams& p, double r_min, double density);

 private:
  void collect(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list);
  double apply(const double* x, double* out) const;  // out = (M + h R_t) x; returns x.out
  double precondition(const double* r, double* z) const;

  LubricationParams p_;
  long solves_ = 0, total_iterations_ = 0;
  double h_ = 0;
  struct Pair {
    std::int32_t i, j;
    Vec3 n, d;
    double jump;  // x velocity of j's Lees-Edwards image relative to j
    LogOrderCoefficients c;
  };
  std::vector<Pair> pairs_;
  // Per particle: mass and moment of inertia, and the inverse 3x3 translation and rotation
  // blocks (6 + 6 values). Vectors hold (v, w) per particle: 6 values.
  std::vector<double> mass_, inertia_, block_inv_;
  std::vector<double> x_, r_, z_, q_, s_;
};

}  // namespace grains
