#pragma once
// Pairwise lubrication for wet scenes (MODEL.md §4): the leading squeeze term between
// particles alpha and beta,
//   F^alpha = (kappa / h) n n.(u^beta - u^alpha),   kappa = 6 pi eta (r_a r_b / (r_a + r_b))^2,
// with the gap h replaced by h_min when smaller (also for overlapping pairs) and the force off
// for h > h_max; optionally a Stokes drag -6 pi eta r (v - u_inf).
//
// The squeeze term is stiff: its damping rate kappa / (h_min m_eff) is ~10^3 eta / tau_I, so an
// explicit update needs dt ~ 1e-3 / eta. The implicit scheme treats it by backward Euler on
// the velocities: (M + h R) v' = M v + h b, where R is the (sparse, symmetric positive
// semi-definite) resistance of the pairs in range and b carries the Lees-Edwards velocity
// jumps; solved matrix-free by preconditioned conjugate gradients. It is stable at any h and
// reaches the overdamped balance R v = F in one step. The engine does one such solve per time
// step, over the whole dt, between the kick and the drift (a Lie split; see simulation.cpp), or
// one per half kick. The solve starts from the velocities before the last kick (the previous
// solution, which already balanced the forces) plus the previous solve's velocity change
// (linear extrapolation); it stops when the residual is `tolerance` times that of the
// unlubricated (kicked) velocities, whatever the start, so the start changes the cost only. The explicit scheme is kept for
// comparison. (A sequential pairwise scheme — exact two-body updates swept over the pairs,
// Shardlow's splitting — was tried and dropped: one sweep is far from the joint solution in
// dense stiff clusters, e.g. a shear stress 360x too small at St = 1e-4, phi = 0.58; see
// docs/stability.md.)
#include <cstdint>
#include <utility>
#include <vector>

#include "core/simd.hpp"
#include "core/tensor3.hpp"
#include "lubrication/lubrication_kernels.hpp"
#include "neighbor/neighbor_list.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

struct LubricationParams {
  enum class Scheme { Implicit, Explicit };
  // Implicit scheme: one solve per time step over dt (Lie split), or one per half kick over dt/2.
  enum class Split { OncePerStep, EachHalfKick };
  enum class Preconditioner { BlockJacobi, SymmetricGaussSeidel };
  double viscosity = 1.0;  // eta, in units of k tau_I / a^2 (so eta = tau_V / tau_I)
  double h_min = 1e-3;
  double h_max = 0.05;
  Scheme scheme = Scheme::Implicit;
  Split split = Split::OncePerStep;
  Preconditioner preconditioner = Preconditioner::BlockJacobi;
  double tolerance = 1e-2;  // implicit solve: residual, relative to that of the unlubricated velocities
  int max_iterations = 500;
  bool stokes_drag = false;
  // The log-order terms (log_order_terms.hpp): the normal one joins the squeeze coefficient,
  // the tangential and rotational ones are TangentialLubrication's.
  bool log_terms = false;
};

struct LubricationStepStats {
  Tensor3 virial{};   // sum x_ij (x) F_ij of the lubrication forces (when requested)
  long pairs = 0;     // pairs in range
  int iterations = 0; // CG iterations of the implicit solve
  double residual = 0;
  double dissipation = 0;  // energy the lubrication dissipated in this call (c w^2 h; implicit: when with_stress)
};

class SqueezeLubrication {
 public:
  explicit SqueezeLubrication(const LubricationParams& p);
  const LubricationParams& params() const { return p_; }
  // A cap on the implicit solve's CG iterations, converged or not (a measurement of the
  // solver's cost floor: grains_bench time --cg-iterations; never a scene field).
  void set_max_iterations(int m) { p_.max_iterations = m; }

  // kappa / h for a pair (h already regularised).
  double coefficient(double ri, double rj, double h) const;

  // Explicit scheme: adds the lubrication forces at the current velocities to p.force.
  void add_forces(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list, bool with_stress,
                  LubricationStepStats& stats);

  // Implicit scheme: replaces the velocities by the backward-Euler solution over h. kicked: the
  // time over which p.force was added to the velocities since the previous solve (the velocities
  // before that kick are the warm start); 0: start from the velocities as they are.
  void implicit_update(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list, double h,
                       bool with_stress, LubricationStepStats& stats, double kicked = 0);

  // The warm start's memory, for checkpoints (a restored run continues bit for bit).
  const std::vector<double>& warm_start_state() const { return last_dv_; }
  std::uint64_t warm_start_generation() const { return last_generation_; }
  void restore_warm_start(std::vector<double> dv, std::uint64_t list_generation) {
    last_dv_ = std::move(dv);
    last_generation_ = list_generation;
  }

  // Solves and iterations since construction (for the run summary).
  long solves() const { return solves_; }
  long total_iterations() const { return total_iterations_; }

  // Positions, the neighbour list or the box changed: the cached geometry (and any pairs the
  // contact loop listed) is stale.
  void invalidate_geometry() {
    geometry_valid_ = false;
    near_listed_ = false;
  }

  // The contact loop may list the pairs in range for the next collection, as its screen would
  // (lub::Kernels::screen; the same pairs and values, in list order): near_pairs() gives it the
  // screen's buffers, sized for the list's `listed` pairs; near_pairs_listed() says it filled
  // them, for the positions, list and box of now; the next collection then skips its screen.
  lub::ScreenOutput* near_pairs(std::size_t listed);
  void near_pairs_listed(std::uint64_t list_generation) {
    near_listed_ = true;
    near_generation_ = list_generation;
  }

  // Largest explicit time step that is stable for a pair at h_min (tightest pair of the scene).
  static double explicit_time_step_limit(const LubricationParams& p, double r_min, double density);

  // Which implementation runs the hot loops (lubrication_kernels.hpp; default: core/simd.hpp's).
  void set_simd_path(SimdPath path);

 private:
  void collect(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list);
  void prepare_solver(const ParticleState& p, double h);
  // out = (diag + h R) v; returns v . out. With z (not null), first v = z + beta v.
  double apply(const double* diag, const double* z, double beta, double* v, double* out) const;
  double precondition_sgs(const double* r, double* z) const;  // z = P^-1 r; returns r.z

  LubricationParams p_;
  const lub::Kernels* kern_;
  bool geometry_valid_ = false;
  bool near_listed_ = false;  // pi_ .. rj_ hold near_out_.count pairs listed by the contact loop
  std::uint64_t near_generation_ = 0;  // for the neighbour list of this generation
  lub::ScreenOutput near_out_{};
  double geometry_h_ = 0;
  long solves_ = 0, total_iterations_ = 0;
  // The previous solve's velocity change (the warm start's extrapolation; per particle x, y, z),
  // valid for the particle order of the neighbour list generation it was made in.
  std::vector<double> last_dv_;
  std::uint64_t last_generation_ = 0;
  // Pairs in range this step, as arrays: i, j; separation d (minimum image) and its r_i, r_j and
  // Lees-Edwards velocity shift dvx (screening output); unit normal n, kappa/h and
  // n . (the shift of j's image); g = sqrt(h kappa/h) n for the solve over h.
  std::size_t pairs_ = 0;
  std::vector<std::int32_t> pi_, pj_;
  std::vector<double> dx_, dy_, dz_, dvx_, ri_, rj_, nx_, ny_, nz_, c_, shift_, gx_, gy_, gz_;
  std::vector<std::int32_t> crossing_;  // pairs with a shift (across the sheared y boundary)
  // The system M + h R (lubrication_kernels.hpp's layout: particle vectors of 4 doubles per
  // particle for stride_ particles): per pair g = sqrt(h kappa/h_gap) n (its block is g g^T); per
  // particle its diagonal (m + h drag) and h drag alone (as vectors: (d, d, d, 0)), its 3x3
  // diagonal block (xx, xy, xz, yy, yz, zz, and 2 unused) and the block's inverse.
  std::vector<lub::SolverPair> sp_;
  std::size_t stride_ = 0;
  std::vector<double> diag_, drag_, blocks_, block_inv_;
  // Work vectors (kept between steps: no allocation in the step loop).
  std::vector<double> x_, r_, z_, q_, s_;
  // Symmetric Gauss-Seidel: for each particle the pairs whose other member comes earlier
  // (lower) or later (upper), with that member's index.
  struct SgsEntry {
    std::int32_t other;
    double hc, nx, ny, nz;
  };
  std::vector<std::int32_t> lower_start_, upper_start_, fill_;
  std::vector<SgsEntry> lower_, upper_;
};

}  // namespace grains
