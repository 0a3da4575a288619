#pragma once
// Pairwise lubrication for wet scenes (MODEL.md §4): the leading squeeze term between
// particles alpha and beta,
//   F^alpha = (kappa / h) n n.(u^beta - u^alpha),   kappa = 6 pi eta (r_a r_b / (r_a + r_b))^2,
// with the gap h replaced by h_min when smaller (also for overlapping pairs) and the force off
// for h > h_max; optionally a Stokes drag -6 pi eta r (v - u_inf).
//
// The squeeze term is stiff: its damping rate kappa / (h_min m_eff) is ~10^3 eta / tau_I, so an
// explicit update needs dt ~ 1e-3 / eta. The implicit scheme treats it by backward Euler on
// the velocities: (M + dt R) v' = M v + dt b, where R is the (sparse, symmetric positive
// semi-definite) resistance of the pairs in range and b carries the Lees-Edwards velocity
// jumps; solved matrix-free by conjugate gradients with a symmetric block Gauss-Seidel preconditioner,
// warm-started from v. It is stable at any dt and reaches the overdamped balance R v = F in
// one step. The explicit scheme is kept for comparison. (A sequential pairwise scheme —
// exact two-body updates swept over the pairs, Shardlow's splitting — was tried and dropped:
// one sweep is far from the joint solution in dense stiff clusters, e.g. a shear stress 360x
// too small at St = 1e-4, phi = 0.58; see docs/stability.md.)
#include <cstdint>
#include <vector>

#include <Eigen/Dense>

#include "contact/contact_forces.hpp"
#include "neighbor/neighbor_list.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

struct LubricationParams {
  enum class Scheme { Implicit, Explicit };
  double viscosity = 1.0;  // eta, in units of k tau_I / a^2 (so eta = tau_V / tau_I)
  double h_min = 1e-3;
  double h_max = 0.05;
  Scheme scheme = Scheme::Implicit;
  double tolerance = 1e-3;  // implicit solve: residual reduction from the warm start
  int max_iterations = 500;
  bool stokes_drag = false;
};

struct LubricationStepStats {
  Tensor3 virial{};   // sum x_ij (x) F_ij of the lubrication forces (when requested)
  long pairs = 0;     // pairs in range
  int iterations = 0; // CG iterations of the implicit solve
  double residual = 0;
  double dissipation = 0;  // energy the lubrication dissipated in this call (c w^2 h)
};

class SqueezeLubrication {
 public:
  explicit SqueezeLubrication(const LubricationParams& p) : p_(p) {}
  const LubricationParams& params() const { return p_; }

  // kappa / h for a pair (h already regularised).
  double coefficient(double ri, double rj, double h) const;

  // Explicit scheme: adds the lubrication forces at the current velocities to p.force.
  void add_forces(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list, bool with_stress,
                  LubricationStepStats& stats);

  // Implicit scheme: replaces the velocities by the backward-Euler solution over dt.
  void implicit_update(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list, double dt,
                       bool with_stress, LubricationStepStats& stats);

  // Positions, the neighbour list or the box changed: the cached geometry is stale.
  void invalidate_geometry() { geometry_valid_ = false; }

  // Largest explicit time step that is stable for a pair at h_min (tightest pair of the scene).
  static double explicit_time_step_limit(const LubricationParams& p, double r_min, double density);

 private:
  void collect(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list);
  void apply(const Eigen::VectorXd& v, Eigen::VectorXd& out, double dt) const;  // out = (M + dt R) v

  LubricationParams p_;
  bool geometry_valid_ = false;
  double geometry_h_ = 0;
  // Pairs in range this step.
  std::vector<std::int32_t> li_, lj_;
  std::vector<Vec3> n_, d_;
  std::vector<double> c_, shift_;  // kappa/h; n . (Lees-Edwards velocity shift of j's image)
  // Solver work vectors (kept between steps: no allocation in the step loop).
  Eigen::VectorXd mass_, drag_, x_, b_, r_, z_, q_, s_;
  std::vector<Eigen::Matrix3d> block_inv_;
  std::vector<std::int32_t> lower_start_, lower_pair_, upper_start_, upper_pair_, fill_;
  struct SgsEntry {
    std::int32_t pair;
    double hc, nx, ny, nz;
  };
  std::vector<SgsEntry> sgs_;
  std::vector<double> block_inv_flat_;
};

}  // namespace grains
