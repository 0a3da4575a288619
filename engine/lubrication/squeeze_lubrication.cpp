#include "lubrication/squeeze_lubrication.hpp"

#include "lubrication/conjugate_gradient.hpp"
#include "lubrication/squeeze_law.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "lubrication/log_order_terms.hpp"

namespace grains {

double SqueezeLubrication::coefficient(double ri, double rj, double h) const {
  const double gap = std::max(h, p_.h_min);
  const double c = squeeze_coefficient(p_.viscosity, reduced_radius(ri, rj), gap);
  return p_.log_terms ? c + log_order_coefficients(p_.viscosity, ri, rj, gap).normal : c;
}

double SqueezeLubrication::explicit_time_step_limit(const LubricationParams& p, double r_min, double density) {
  const double m = density * 4.0 / 3.0 * std::numbers::pi * r_min * r_min * r_min;
  const double meff = 0.5 * m;
  const double c = squeeze_coefficient(p.viscosity, 0.5 * r_min, p.h_min);  // the smallest pair
  return 2.0 * meff / c;  // explicit damping m dw/dt = -c w is stable for dt < 2 m / c
}

SqueezeLubrication::SqueezeLubrication(const LubricationParams& p) : p_(p), kern_(&lub::kernels(default_simd_path())) {}

void SqueezeLubrication::set_simd_path(SimdPath path) { kern_ = &lub::kernels(path); }

namespace {
// |r|^2 over n values (n a multiple of 8), in lub::kLanes lanes.
double norm2(const double* __restrict r, std::size_t n) {
  double acc[lub::kLanes] = {};
  for (std::size_t k = 0; k < n; k += lub::kLanes)
    for (std::size_t l = 0; l < lub::kLanes; ++l) acc[l] += r[k + l] * r[k + l];
  return lub::reduce8(acc);
}

// y = B x for particle i's inverse block (lub::block_entry's layout).
inline void inverse_mul(const double* inv, std::size_t i, const double x[3], double y[3]) {
  for (int a = 0; a < 3; ++a)
    y[a] = inv[lub::block_entry(i, a, 0)] * x[0] + inv[lub::block_entry(i, a, 1)] * x[1] +
           inv[lub::block_entry(i, a, 2)] * x[2];
}
}  // namespace

lub::ScreenOutput* SqueezeLubrication::near_pairs(std::size_t listed) {
  // The scalar screen writes each listed pair before deciding whether it stays: one spare slot.
  const std::size_t cap = listed + 1;
  for (auto* v : {&pi_, &pj_}) v->resize(cap);
  for (auto* v : {&dx_, &dy_, &dz_, &dvx_, &ri_, &rj_, &nx_, &ny_, &nz_, &c_, &shift_}) v->resize(cap);
  near_out_ = {pi_.data(), pj_.data(), dx_.data(), dy_.data(), dz_.data(), dvx_.data(), ri_.data(), rj_.data(), 0};
  near_listed_ = false;
  return &near_out_;
}

void SqueezeLubrication::collect(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list) {
  if (near_listed_ && near_generation_ == list.generation()) {
    pairs_ = near_out_.count;  // the contact loop screened the list for the same positions
  } else {
    lub::ScreenOutput& out = *near_pairs(list.size());
    lub::ScreenInput in{list.pair_i.data(), list.pair_j.data(), p.body.data(), 0, list.size(),
                        box.lx, box.ly, box.lz, 0.5 * box.ly, box.offset, box.velocity_jump(), p_.h_max};
    kern_->screen(in, out);
    pairs_ = out.count;
  }
  const lub::PairValues v{dx_.data(), dy_.data(), dz_.data(), dvx_.data(), ri_.data(), rj_.data(),
                          nx_.data(), ny_.data(), nz_.data(), c_.data(),  shift_.data(), pairs_,
                          squeeze_prefactor(p_.viscosity), p_.h_min};
  kern_->values(v);
  if (p_.log_terms) {
    // The normal log-order term joins kappa / h (log_order_terms.hpp).
    for (std::size_t k = 0; k < pairs_; ++k) {
      const double dist = std::sqrt(dx_[k] * dx_[k] + dy_[k] * dy_[k] + dz_[k] * dz_[k]);
      const double gap = std::max(dist - ri_[k] - rj_[k], p_.h_min);
      c_[k] += log_order_coefficients(p_.viscosity, ri_[k], rj_[k], gap).normal;
    }
  }
}

void SqueezeLubrication::add_forces(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                    bool with_stress, LubricationStepStats& stats) {
  collect(p, box, list);
  geometry_valid_ = false;
  stats = LubricationStepStats{};
  stats.pairs = static_cast<long>(pairs_);
  for (std::size_t k = 0; k < pairs_; ++k) {
    const Body& a = p.body[pi_[k]];
    const Body& b = p.body[pj_[k]];
    const Vec3 n{nx_[k], ny_[k], nz_[k]};
    const double ck = c_[k];
    const double w = n.x * (a.vx - b.vx) + n.y * (a.vy - b.vy) + n.z * (a.vz - b.vz) + shift_[k];
    const Vec3 f = (-ck * w) * n;
    p.force[pi_[k]] += f;
    p.force[pj_[k]] -= f;
    stats.dissipation += ck * w * w;  // a power here: the caller multiplies by dt
    if (with_stress) {
      add_pair_virial(stats.virial.data(), Vec3{dx_[k], dy_[k], dz_[k]}, f);
    }
  }
  if (p_.stokes_drag) {
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Body& b = p.body[i];
      const double g = 6.0 * std::numbers::pi * p_.viscosity * b.radius;
      p.force[i] -= g * Vec3{b.vx - box.shear_rate * b.y, b.vy, b.vz};
    }
  }
}

double SqueezeLubrication::apply(const double* __restrict diag, const double* __restrict z, double beta,
                                 double* __restrict v, double* __restrict out) const {
  double vav = kern_->diagonal(diag, z, beta, v, out, 4 * stride_);
  // The pairs come sorted by i (the Verlet list's order).
  return vav + kern_->pairs(sp_.data(), sp_.size(), v, out);
}

double SqueezeLubrication::precondition_sgs(const double* __restrict r, double* __restrict z) const {
  // Symmetric block Gauss-Seidel, P = (D + L) D^-1 (D + U) with 3x3 particle blocks D and the
  // rank-one pair blocks A_ij = -h c n n^T: a forward and a backward sweep.
  const std::size_t n = stride_;
  const double* __restrict inv = block_inv_.data();
  auto gather = [&](const std::vector<std::int32_t>& start, const std::vector<SgsEntry>& entries, std::size_t i,
                    double acc[3]) {
    for (std::int32_t q = start[i]; q < start[i + 1]; ++q) {
      const SgsEntry& e = entries[q];
      const std::size_t o = 4 * static_cast<std::size_t>(e.other);
      const double w = e.hc * (e.nx * z[o] + e.ny * z[o + 1] + e.nz * z[o + 2]);
      acc[0] += w * e.nx;
      acc[1] += w * e.ny;
      acc[2] += w * e.nz;
    }
  };
  for (std::size_t i = 0; i < n; ++i) {
    double acc[3] = {r[4 * i], r[4 * i + 1], r[4 * i + 2]};
    gather(lower_start_, lower_, i, acc);
    inverse_mul(inv, i, acc, z + 4 * i);
    z[4 * i + 3] = 0;
  }
  // z holds y = (D+L)^-1 r; the backward sweep solves (D+U) z = D y:
  // z_i = y_i + D_i^-1 sum over later neighbours o of h c n (n . z_o).
  double rz = 0;
  for (std::size_t i = n; i-- > 0;) {
    double acc[3] = {0, 0, 0}, dz[3];
    gather(upper_start_, upper_, i, acc);
    inverse_mul(inv, i, acc, dz);
    z[4 * i] += dz[0];
    z[4 * i + 1] += dz[1];
    z[4 * i + 2] += dz[2];
    rz += r[4 * i] * z[4 * i] + r[4 * i + 1] * z[4 * i + 1] + r[4 * i + 2] * z[4 * i + 2];
  }
  return rz;
}

void SqueezeLubrication::prepare_solver(const ParticleState& p, double h) {
  const std::size_t n = p.size(), np = pairs_;
  const std::size_t stride = (n + lub::kLanes - 1) / lub::kLanes * lub::kLanes;
  stride_ = stride;
  diag_.resize(4 * stride);
  drag_.resize(4 * stride);
  blocks_.resize(8 * stride);
  block_inv_.resize(12 * stride);
  // The padding entries (4th component, padding particles) stay zero.
  if (x_.size() != 4 * stride)
    for (auto* v : {&x_, &r_, &z_, &q_, &s_}) v->assign(4 * stride, 0.0);
  // Diagonal blocks D_i = (m_i + h drag_i) I + sum over i's pairs of g g^T.
  for (std::size_t i = 0; i < stride; ++i) {
    // Padding particles: unit mass, no pairs.
    const double drag = i < n && p_.stokes_drag ? h * 6.0 * std::numbers::pi * p_.viscosity * p.body[i].radius : 0.0;
    const double m = i < n ? p.body[i].mass + drag : 1.0;
    for (int c = 0; c < 3; ++c) {
      drag_[4 * i + c] = drag;
      diag_[4 * i + c] = m;
    }
    drag_[4 * i + 3] = diag_[4 * i + 3] = 0;
    double* d = &blocks_[8 * i];
    d[0] = d[3] = d[5] = m;
    d[1] = d[2] = d[4] = d[6] = d[7] = 0;
  }
  for (auto* v : {&gx_, &gy_, &gz_}) v->resize(np + 1);
  kern_->scale(nx_.data(), ny_.data(), nz_.data(), c_.data(), h, gx_.data(), gy_.data(), gz_.data(), np);
  sp_.resize(np);
  kern_->pair_blocks(gx_.data(), gy_.data(), gz_.data(), pi_.data(), pj_.data(), np, sp_.data(), blocks_.data());
  crossing_.clear();
  for (std::size_t k = 0; k < np; ++k)
    if (shift_[k] != 0) crossing_.push_back(static_cast<std::int32_t>(k));
  kern_->block_inverse(blocks_.data(), block_inv_.data(), stride);
  if (p_.preconditioner == LubricationParams::Preconditioner::SymmetricGaussSeidel) {
    auto build = [&](bool lower, std::vector<std::int32_t>& start, std::vector<SgsEntry>& entries) {
      start.assign(stride + 1, 0);
      for (std::size_t k = 0; k < np; ++k) {
        const std::int32_t a = pi_[k], b = pj_[k];
        ++start[(lower ? std::max(a, b) : std::min(a, b)) + 1];
      }
      for (std::size_t i = 0; i < stride; ++i) start[i + 1] += start[i];
      entries.resize(np);
      fill_.assign(start.begin(), start.end() - 1);
      for (std::size_t k = 0; k < np; ++k) {
        const std::int32_t hi = std::max(pi_[k], pj_[k]), lo = std::min(pi_[k], pj_[k]);
        const std::int32_t row = lower ? hi : lo;
        entries[fill_[row]++] = {lower ? lo : hi, h * c_[k], nx_[k], ny_[k], nz_[k]};
      }
    };
    build(true, lower_start_, lower_);
    build(false, upper_start_, upper_);
  }
}

void SqueezeLubrication::implicit_update(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                         double h, bool with_stress, LubricationStepStats& stats, double kicked) {
  const std::size_t n = p.size(), dim = 3 * n;
  const std::size_t stride = (n + lub::kLanes - 1) / lub::kLanes * lub::kLanes;
  // The geometry (pairs in range, kappa/h, the preconditioner) is shared by consecutive solves
  // over the same h unless something moved in between (the half kicks of one step's end and
  // the next one's start).
  if (!geometry_valid_ || h != geometry_h_ || stride_ != stride || x_.size() != 4 * stride) {
    collect(p, box, list);
    prepare_solver(p, h);
    geometry_valid_ = true;
    geometry_h_ = h;
  }
  stats = LubricationStepStats{};
  stats.pairs = static_cast<long>(pairs_);
  const bool jacobi = p_.preconditioner == LubricationParams::Preconditioner::BlockJacobi;
  const double* inv = block_inv_.data();
  double* __restrict x = x_.data();
  double* __restrict r = r_.data();
  double* __restrict z = z_.data();
  double* __restrict q = q_.data();
  double* __restrict s = s_.data();
  // The system (M + h R) v' = M v + h (drag u_inf - sum_pairs c (n . shift) n), v the kicked
  // velocities. Its residual at v' = v is the lubrication (and drag) impulse over h that the
  // unlubricated velocities would receive: the scale of the solve, which has converged when
  // the residual is `tolerance` times that, whatever the warm start.
  // Warm start, from the velocities before the kick (the previous solution, in balance with
  // the forces then), u = v - kicked F / m: plus the velocity change of the previous solve
  // (linear extrapolation: it carries the inertial part of the balance) when there is one for
  // the same particle order; else plus the kick's impulse through the diagonal block,
  // D_i^-1 (kicked F_i) (exact for a particle with no lubricated pair). x = v + delta, and the
  // residual follows as r - (M + h R) delta.
  const bool extrapolate = kicked > 0 && last_dv_.size() == dim && last_generation_ == list.generation();
  for (std::size_t i = 0; i < n; ++i) {
    const Body& u = p.body[i];
    x[4 * i] = u.vx;
    x[4 * i + 1] = u.vy;
    x[4 * i + 2] = u.vz;
    r[4 * i] = drag_[4 * i] * (box.shear_rate * u.y);
    r[4 * i + 1] = 0;
    r[4 * i + 2] = 0;
    double dv[3] = {0, 0, 0};
    if (kicked > 0) {
      const Vec3& f = p.force[i];
      const double imp[3] = {kicked * f.x, kicked * f.y, kicked * f.z};
      if (extrapolate) {
        dv[0] = last_dv_[3 * i];
        dv[1] = last_dv_[3 * i + 1];
        dv[2] = last_dv_[3 * i + 2];
      } else {
        inverse_mul(inv, i, imp, dv);
      }
      dv[0] -= imp[0] * u.inv_mass;
      dv[1] -= imp[1] * u.inv_mass;
      dv[2] -= imp[2] * u.inv_mass;
    }
    z[4 * i] = dv[0];
    z[4 * i + 1] = dv[1];
    z[4 * i + 2] = dv[2];
  }
  // r = h b - (h drag + h R) v: the drag part above, the pairs through the product, and the
  // Lees-Edwards shifts of the pairs across the sheared boundary.
  apply(drag_.data(), nullptr, 0, x, q);
  for (const std::int32_t k : crossing_) {
    const std::size_t i = 4 * static_cast<std::size_t>(pi_[k]), j = 4 * static_cast<std::size_t>(pj_[k]);
    const double w = std::sqrt(h * c_[k]) * shift_[k];
    r[i] -= w * gx_[k];
    r[i + 1] -= w * gy_[k];
    r[i + 2] -= w * gz_[k];
    r[j] += w * gx_[k];
    r[j + 1] += w * gy_[k];
    r[j + 2] += w * gz_[k];
  }
  for (std::size_t k = 0; k < 4 * stride; ++k) r[k] -= q[k];
  const double ref2 = norm2(r, 4 * stride);
  const double ref = std::max(std::sqrt(ref2), 1e-300);
  double res2 = ref2, rz = 0;
  // x = v + delta, r -= (M + h R) delta, and the preconditioned residual into s (the first
  // search direction).
  if (kicked > 0)
    apply(diag_.data(), nullptr, 0, z, q);
  else
    std::fill(q, q + 4 * stride, 0.0);
  kern_->update(1.0, z, q, x, r, jacobi ? inv : nullptr, s, stride, &res2, &rz);
  const double goal2 = p_.tolerance * p_.tolerance * ref * ref;
  int it = 0;
  if (res2 > goal2) {
    if (!jacobi) rz = precondition_sgs(r, s);
    // The first search direction s is the preconditioned residual, already in s; later ones,
    // s = z + beta s, are formed in the product's first pass, and block-Jacobi preconditions r
    // into z in the update's pass.
    struct Ops {
      SqueezeLubrication& sq;
      bool jacobi;
      const double* inv;
      double *x, *r, *z, *q, *s;
      std::size_t stride;
      double rz = 0;
      double product(bool first, double beta) { return sq.apply(sq.diag_.data(), first ? nullptr : z, beta, s, q); }
      double advance(double alpha) {
        double r2 = 0;
        sq.kern_->update(alpha, s, q, x, r, jacobi ? inv : nullptr, z, stride, &r2, &rz);
        return r2;
      }
      double precondition() { return jacobi ? rz : sq.precondition_sgs(r, z); }
    } ops{*this, jacobi, inv, x, r, z, q, s, stride};
    it = lub::preconditioned_cg(ops, rz, goal2, p_.max_iterations, res2);
  }
  stats.iterations = it;
  stats.residual = std::sqrt(res2) / ref;
  ++solves_;
  total_iterations_ += it;

  // The lubrication force that acted, for the stress and the energy balance (when asked):
  // F_i = -c (n . (v'_i - v'_j + shift)) n.
  for (std::size_t k = 0; with_stress && k < pairs_; ++k) {
    const std::size_t i = static_cast<std::size_t>(pi_[k]), j = static_cast<std::size_t>(pj_[k]);
    const double ex = nx_[k], ey = ny_[k], ez = nz_[k], c = c_[k];
    const double w = ex * (x[4 * i] - x[4 * j]) + ey * (x[4 * i + 1] - x[4 * j + 1]) + ez * (x[4 * i + 2] - x[4 * j + 2]) +
                     shift_[k];
    stats.dissipation += h * c * w * w;
    const double fm = -c * w;
    const double dd[3] = {dx_[k], dy_[k], dz_[k]}, ff[3] = {fm * ex, fm * ey, fm * ez};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) stats.virial[3 * a + b] += dd[a] * ff[b];
  }
  if (kicked > 0) {
    last_dv_.resize(dim);
    last_generation_ = list.generation();
  }
  for (std::size_t i = 0; i < n; ++i) {
    Body& u = p.body[i];
    const double vx = x[4 * i], vy = x[4 * i + 1], vz = x[4 * i + 2];
    if (kicked > 0) {
      // This solve's velocity change since the pre-kick velocities: the next warm start.
      const Vec3& f = p.force[i];
      last_dv_[3 * i] = vx - (u.vx - kicked * f.x * u.inv_mass);
      last_dv_[3 * i + 1] = vy - (u.vy - kicked * f.y * u.inv_mass);
      last_dv_[3 * i + 2] = vz - (u.vz - kicked * f.z * u.inv_mass);
    }
    if (with_stress) {
      // Backward Euler also removes (1/2) m |v' - v|^2: dissipation of the scheme.
      const double dx = vx - u.vx, dy = vy - u.vy, dz = vz - u.vz;
      stats.dissipation += 0.5 * u.mass * (dx * dx + dy * dy + dz * dz);
    }
    u.vx = vx;
    u.vy = vy;
    u.vz = vz;
  }
}

}  // namespace grains
