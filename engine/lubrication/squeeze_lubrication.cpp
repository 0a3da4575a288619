#include "lubrication/squeeze_lubrication.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "lubrication/log_order_terms.hpp"

namespace grains {

double SqueezeLubrication::coefficient(double ri, double rj, double h) const {
  const double a = ri * rj / (ri + rj);
  const double gap = std::max(h, p_.h_min);
  const double c = 6.0 * std::numbers::pi * p_.viscosity * a * a / gap;
  return p_.log_terms ? c + log_order_coefficients(p_.viscosity, ri, rj, gap).normal : c;
}

double SqueezeLubrication::explicit_time_step_limit(const LubricationParams& p, double r_min, double density) {
  const double m = density * 4.0 / 3.0 * std::numbers::pi * r_min * r_min * r_min;
  const double meff = 0.5 * m;
  const double a = 0.5 * r_min;
  const double c = 6.0 * std::numbers::pi * p.viscosity * a * a / p.h_min;
  return 2.0 * meff / c;  // explicit damping m dw/dt = -c w is stable for dt < 2 m / c
}

namespace {
// Sums in four interleaved partial sums: a single running sum is one dependency chain the
// compiler must keep in order (no vectorisation, one add per latency); four are not.
constexpr std::size_t kLanes = 4;
inline double lanes_total(const double* a) { return (a[0] + a[1]) + (a[2] + a[3]); }

// x += alpha s, r -= alpha q; returns |r|^2.
double axpy_pair_norm2(double alpha, const double* __restrict s, const double* __restrict q, double* __restrict x,
                       double* __restrict r, std::size_t dim) {
  double acc[kLanes] = {0, 0, 0, 0};
  std::size_t k = 0;
  for (; k + kLanes <= dim; k += kLanes)
    for (std::size_t l = 0; l < kLanes; ++l) {
      x[k + l] += alpha * s[k + l];
      r[k + l] -= alpha * q[k + l];
      acc[l] += r[k + l] * r[k + l];
    }
  for (; k < dim; ++k) {
    x[k] += alpha * s[k];
    r[k] -= alpha * q[k];
    acc[0] += r[k] * r[k];
  }
  return lanes_total(acc);
}

double norm2(const double* __restrict r, std::size_t dim) {
  double acc[kLanes] = {0, 0, 0, 0};
  std::size_t k = 0;
  for (; k + kLanes <= dim; k += kLanes)
    for (std::size_t l = 0; l < kLanes; ++l) acc[l] += r[k + l] * r[k + l];
  for (; k < dim; ++k) acc[0] += r[k] * r[k];
  return lanes_total(acc);
}

// y = B x for a symmetric 3x3 block stored as (xx, xy, xz, yy, yz, zz).
inline void sym_mul(const double* m, const double* x, double* y) {
  y[0] = m[0] * x[0] + m[1] * x[1] + m[2] * x[2];
  y[1] = m[1] * x[0] + m[3] * x[1] + m[4] * x[2];
  y[2] = m[2] * x[0] + m[4] * x[1] + m[5] * x[2];
}
}  // namespace

void SqueezeLubrication::collect(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list) {
  pairs_.clear();
  const std::size_t np = list.size();
  const std::int32_t* __restrict li = list.pair_i.data();
  const std::int32_t* __restrict lj = list.pair_j.data();
  const Body* __restrict body = p.body.data();
  const double jump = box.velocity_jump(), half_ly = 0.5 * box.ly;
  constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52: x + kMagic - kMagic rounds to nearest
  // A pair is lubricated when h = |d| - r_i - r_j <= h_max; the squared distance rejects the
  // rest without a square root (with a margin far above round-off, the exact test follows).
  for (std::size_t k = 0; k < np; ++k) {
    const Body& a = body[li[k]];
    const Body& b = body[lj[k]];
    Vec3 d{a.x - b.x, a.y - b.y, a.z - b.z};
    double dvx = 0;
    if (d.y > half_ly) {
      d.y -= box.ly;
      d.x -= box.offset;
      dvx = -jump;
    } else if (d.y < -half_ly) {
      d.y += box.ly;
      d.x += box.offset;
      dvx = jump;
    }
    d.x -= box.lx * ((d.x / box.lx + kMagic) - kMagic);
    d.z -= box.lz * ((d.z / box.lz + kMagic) - kMagic);
    const double reach = a.radius + b.radius + p_.h_max;
    const double r2 = d.x * d.x + d.y * d.y + d.z * d.z;
    if (r2 > reach * reach * (1.0 + 1e-9)) continue;
    const double dist = std::sqrt(r2);
    const double h = dist - a.radius - b.radius;
    if (h > p_.h_max) continue;
    const double inv = 1.0 / dist;
    const Vec3 n{d.x * inv, d.y * inv, d.z * inv};
    pairs_.push_back({li[k], lj[k], n, d, coefficient(a.radius, b.radius, h), n.x * dvx});
  }
}

void SqueezeLubrication::add_forces(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                    bool with_stress, LubricationStepStats& stats) {
  collect(p, box, list);
  geometry_valid_ = false;
  stats = LubricationStepStats{};
  stats.pairs = static_cast<long>(pairs_.size());
  for (const LubricatedPair& e : pairs_) {
    const Body& a = p.body[e.i];
    const Body& b = p.body[e.j];
    const Vec3& n = e.n;
    const double w = n.x * (a.vx - b.vx) + n.y * (a.vy - b.vy) + n.z * (a.vz - b.vz) + e.shift;
    const Vec3 f = (-e.c * w) * n;
    p.force[e.i] += f;
    p.force[e.j] -= f;
    stats.dissipation += e.c * w * w;  // a power here: the caller multiplies by dt
    if (with_stress) {
      const double dd[3] = {e.d.x, e.d.y, e.d.z}, ff[3] = {f.x, f.y, f.z};
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) stats.virial[3 * r + c] += dd[r] * ff[c];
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

double SqueezeLubrication::apply(const double* __restrict v, double* __restrict out) const {
  const std::size_t n = diag_.size();
  double vav = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double m = diag_[i];
    const double a = v[3 * i], b = v[3 * i + 1], c = v[3 * i + 2];
    out[3 * i] = m * a;
    out[3 * i + 1] = m * b;
    out[3 * i + 2] = m * c;
    vav += m * (a * a + b * b + c * c);
  }
  // The pairs come sorted by i (the Verlet list's order): i's share is summed in registers and
  // stored once per run of equal i.
  std::size_t cur = 0;
  double vi[3] = {0, 0, 0}, acc[3] = {0, 0, 0};
  bool open = false;
  for (const SolverPair& e : sp_) {
    const std::size_t i = 3 * static_cast<std::size_t>(e.i), j = 3 * static_cast<std::size_t>(e.j);
    if (!open || i != cur) {
      if (open) {
        out[cur] += acc[0];
        out[cur + 1] += acc[1];
        out[cur + 2] += acc[2];
      }
      cur = i;
      open = true;
      vi[0] = v[i];
      vi[1] = v[i + 1];
      vi[2] = v[i + 2];
      acc[0] = acc[1] = acc[2] = 0;
    }
    // The pair's block is h c n n^T = g g^T.
    const double w = e.gx * (vi[0] - v[j]) + e.gy * (vi[1] - v[j + 1]) + e.gz * (vi[2] - v[j + 2]);
    vav += w * w;
    acc[0] += w * e.gx;
    acc[1] += w * e.gy;
    acc[2] += w * e.gz;
    out[j] -= w * e.gx;
    out[j + 1] -= w * e.gy;
    out[j + 2] -= w * e.gz;
  }
  if (open) {
    out[cur] += acc[0];
    out[cur + 1] += acc[1];
    out[cur + 2] += acc[2];
  }
  return vav;
}


double SqueezeLubrication::precondition(const double* __restrict r, double* __restrict z) const {
  const std::size_t n = diag_.size();
  const double* __restrict inv = block_inv_.data();
  if (p_.preconditioner == LubricationParams::Preconditioner::BlockJacobi) {
    double rz = 0;
    for (std::size_t i = 0; i < n; ++i) {
      sym_mul(inv + 6 * i, r + 3 * i, z + 3 * i);
      rz += r[3 * i] * z[3 * i] + r[3 * i + 1] * z[3 * i + 1] + r[3 * i + 2] * z[3 * i + 2];
    }
    return rz;
  }
  // Symmetric block Gauss-Seidel, P = (D + L) D^-1 (D + U) with 3x3 particle blocks D and the
  // rank-one pair blocks A_ij = -h c n n^T: a forward and a backward sweep.
  auto gather = [&](const std::vector<std::int32_t>& start, const std::vector<SgsEntry>& entries, std::size_t i,
                    double acc[3]) {
    for (std::int32_t q = start[i]; q < start[i + 1]; ++q) {
      const SgsEntry& e = entries[q];
      const std::size_t o = 3 * static_cast<std::size_t>(e.other);
      const double w = e.hc * (e.nx * z[o] + e.ny * z[o + 1] + e.nz * z[o + 2]);
      acc[0] += w * e.nx;
      acc[1] += w * e.ny;
      acc[2] += w * e.nz;
    }
  };
  for (std::size_t i = 0; i < n; ++i) {
    double acc[3] = {r[3 * i], r[3 * i + 1], r[3 * i + 2]};
    gather(lower_start_, lower_, i, acc);
    sym_mul(inv + 6 * i, acc, z + 3 * i);
  }
  // z holds y = (D+L)^-1 r; the backward sweep solves (D+U) z = D y:
  // z_i = y_i + D_i^-1 sum over later neighbours o of h c n (n . z_o).
  double rz = 0;
  for (std::size_t i = n; i-- > 0;) {
    double acc[3] = {0, 0, 0}, dz[3];
    gather(upper_start_, upper_, i, acc);
    sym_mul(inv + 6 * i, acc, dz);
    z[3 * i] += dz[0];
    z[3 * i + 1] += dz[1];
    z[3 * i + 2] += dz[2];
    rz += r[3 * i] * z[3 * i] + r[3 * i + 1] * z[3 * i + 1] + r[3 * i + 2] * z[3 * i + 2];
  }
  return rz;
}

void SqueezeLubrication::prepare_solver(const ParticleState& p, double h) {
  const std::size_t n = p.size(), np = pairs_.size();
  diag_.resize(n);
  block_inv_.resize(6 * n);
  for (auto* v : {&x_, &r_, &z_, &q_, &s_}) v->resize(3 * n);
  // Diagonal blocks D_i = (m_i + h drag_i) I + sum over i's pairs of h c n n^T, then inverted.
  for (std::size_t i = 0; i < n; ++i) {
    const Body& q = p.body[i];
    diag_[i] = q.mass + (p_.stokes_drag ? h * 6.0 * std::numbers::pi * p_.viscosity * q.radius : 0.0);
    double* d = &block_inv_[6 * i];
    d[0] = d[3] = d[5] = diag_[i];
    d[1] = d[2] = d[4] = 0;
  }
  sp_.resize(np);
  gshift_.resize(np);
  for (std::size_t k = 0; k < np; ++k) {
    const Vec3& e = pairs_[k].n;
    const double hc = h * pairs_[k].c, g = std::sqrt(hc);
    sp_[k] = {pairs_[k].i, pairs_[k].j, g * e.x, g * e.y, g * e.z};
    gshift_[k] = g * pairs_[k].shift;
    const double add[6] = {hc * e.x * e.x, hc * e.x * e.y, hc * e.x * e.z, hc * e.y * e.y, hc * e.y * e.z, hc * e.z * e.z};
    double* di = &block_inv_[6 * static_cast<std::size_t>(pairs_[k].i)];
    double* dj = &block_inv_[6 * static_cast<std::size_t>(pairs_[k].j)];
    for (int c = 0; c < 6; ++c) {
      di[c] += add[c];
      dj[c] += add[c];
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    double* d = &block_inv_[6 * i];
    const double a = d[0], b = d[1], c = d[2], e = d[3], f = d[4], g = d[5];
    // Cofactors of the symmetric positive definite block [[a b c] [b e f] [c f g]].
    const double c00 = e * g - f * f, c01 = c * f - b * g, c02 = b * f - c * e;
    const double c11 = a * g - c * c, c12 = b * c - a * f, c22 = a * e - b * b;
    const double inv_det = 1.0 / (a * c00 + b * c01 + c * c02);
    d[0] = c00 * inv_det;
    d[1] = c01 * inv_det;
    d[2] = c02 * inv_det;
    d[3] = c11 * inv_det;
    d[4] = c12 * inv_det;
    d[5] = c22 * inv_det;
  }
  if (p_.preconditioner == LubricationParams::Preconditioner::SymmetricGaussSeidel) {
    auto build = [&](bool lower, std::vector<std::int32_t>& start, std::vector<SgsEntry>& entries) {
      start.assign(n + 1, 0);
      for (std::size_t k = 0; k < np; ++k) {
        const std::int32_t a = pairs_[k].i, b = pairs_[k].j;
        ++start[(lower ? std::max(a, b) : std::min(a, b)) + 1];
      }
      for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
      entries.resize(np);
      fill_.assign(start.begin(), start.end() - 1);
      for (std::size_t k = 0; k < np; ++k) {
        const std::int32_t hi = std::max(pairs_[k].i, pairs_[k].j), lo = std::min(pairs_[k].i, pairs_[k].j);
        const std::int32_t row = lower ? hi : lo;
        const Vec3& e = pairs_[k].n;
        entries[fill_[row]++] = {lower ? lo : hi, h * pairs_[k].c, e.x, e.y, e.z};
      }
    };
    build(true, lower_start_, lower_);
    build(false, upper_start_, upper_);
  }
}

void SqueezeLubrication::implicit_update(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                         double h, bool with_stress, LubricationStepStats& stats, double kicked) {
  const std::size_t n = p.size(), dim = 3 * n;
  // The geometry (pairs in range, kappa/h, the preconditioner) is shared by consecutive solves
  // over the same h unless something moved in between (the half kicks of one step's end and
  // the next one's start).
  if (!geometry_valid_ || h != geometry_h_ || x_.size() != dim) {
    collect(p, box, list);
    prepare_solver(p, h);
    geometry_valid_ = true;
    geometry_h_ = h;
  }
  stats = LubricationStepStats{};
  stats.pairs = static_cast<long>(pairs_.size());
  double* __restrict x = x_.data();
  double* __restrict r = r_.data();
  double* __restrict z = z_.data();
  double* __restrict q = q_.data();
  double* __restrict s = s_.data();
  // The system (M + h R) v' = M v + h (drag u_inf - sum_pairs c (n . shift) n), v the kicked
  // velocities. Its residual at v' = v is the lubrication (and drag) impulse over h that the
  // unlubricated velocities would receive: the scale of the solve, which has converged when
  // the residual is `tolerance` times that, whatever the warm start.
  double ref2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Body& u = p.body[i];
    s[3 * i] = u.vx;
    s[3 * i + 1] = u.vy;
    s[3 * i + 2] = u.vz;
    const double drag = diag_[i] - u.mass;
    r[3 * i] = -drag * (u.vx - box.shear_rate * u.y);
    r[3 * i + 1] = -drag * u.vy;
    r[3 * i + 2] = -drag * u.vz;
  }
  for (std::size_t k = 0; k < sp_.size(); ++k) {
    const SolverPair& e = sp_[k];
    const std::size_t i = 3 * static_cast<std::size_t>(e.i), j = 3 * static_cast<std::size_t>(e.j);
    const double w = e.gx * (s[i] - s[j]) + e.gy * (s[i + 1] - s[j + 1]) + e.gz * (s[i + 2] - s[j + 2]) + gshift_[k];
    r[i] -= w * e.gx;
    r[i + 1] -= w * e.gy;
    r[i + 2] -= w * e.gz;
    r[j] += w * e.gx;
    r[j + 1] += w * e.gy;
    r[j + 2] += w * e.gz;
  }
  ref2 = norm2(r, dim);
  const double ref = std::max(std::sqrt(ref2), 1e-300);
  double res2 = ref2;
  // Warm start, from the velocities before the kick (the previous solution, in balance with
  // the forces then), u = v - kicked F / m: plus the velocity change of the previous solve
  // (linear extrapolation: it carries the inertial part of the balance) when there is one for
  // the same particle order; else plus the kick's impulse through the diagonal block,
  // D_i^-1 (kicked F_i) (exact for a particle with no lubricated pair). x = v + delta, and the
  // residual follows as r - (M + h R) delta.
  const bool extrapolate = kicked > 0 && last_dv_.size() == dim && last_generation_ == list.generation();
  if (kicked > 0) {
    for (std::size_t i = 0; i < n; ++i) {
      const Body& u = p.body[i];
      const Vec3& f = p.force[i];
      const double imp[3] = {kicked * f.x, kicked * f.y, kicked * f.z};
      double dv[3];
      if (extrapolate) {
        dv[0] = last_dv_[3 * i];
        dv[1] = last_dv_[3 * i + 1];
        dv[2] = last_dv_[3 * i + 2];
      } else {
        sym_mul(&block_inv_[6 * i], imp, dv);
      }
      z[3 * i] = dv[0] - imp[0] * u.inv_mass;
      z[3 * i + 1] = dv[1] - imp[1] * u.inv_mass;
      z[3 * i + 2] = dv[2] - imp[2] * u.inv_mass;
    }
    apply(z, q);
    res2 = 0;
    for (std::size_t k = 0; k < dim; ++k) {
      x[k] = s[k] + z[k];
      r[k] -= q[k];
      res2 += r[k] * r[k];
    }
  } else {
    std::copy(s, s + dim, x);
  }
  const double goal2 = p_.tolerance * p_.tolerance * ref * ref;
  int it = 0;
  if (res2 > goal2) {
    double rz = precondition(r, z);
    std::copy(z, z + dim, s);
    while (it < p_.max_iterations) {
      const double sas = apply(s, q);
      const double alpha = rz / sas;
      res2 = axpy_pair_norm2(alpha, s, q, x, r, dim);
      ++it;
      if (res2 <= goal2) break;
      const double rz_new = precondition(r, z);
      const double beta = rz_new / rz;
      for (std::size_t k = 0; k < dim; ++k) s[k] = z[k] + beta * s[k];
      rz = rz_new;
    }
  }
  stats.iterations = it;
  stats.residual = std::sqrt(res2) / ref;
  ++solves_;
  total_iterations_ += it;

  // The lubrication force that acted, for the stress and the energy balance (when asked):
  // F_i = -c (n . (v'_i - v'_j + shift)) n.
  for (std::size_t k = 0; with_stress && k < sp_.size(); ++k) {
    const LubricatedPair& g = pairs_[k];
    const Vec3& e = g.n;
    const std::size_t i = 3 * static_cast<std::size_t>(g.i), j = 3 * static_cast<std::size_t>(g.j);
    const double w = e.x * (x[i] - x[j]) + e.y * (x[i + 1] - x[j + 1]) + e.z * (x[i + 2] - x[j + 2]) + g.shift;
    stats.dissipation += h * g.c * w * w;
    {
      const double fm = -g.c * w;
      const double dd[3] = {g.d.x, g.d.y, g.d.z}, ff[3] = {fm * e.x, fm * e.y, fm * e.z};
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) stats.virial[3 * a + c] += dd[a] * ff[c];
    }
  }
  if (kicked > 0) {
    // This solve's velocity change since the pre-kick velocities: the next warm start.
    last_dv_.resize(dim);
    last_generation_ = list.generation();
    for (std::size_t i = 0; i < n; ++i) {
      const Body& u = p.body[i];
      const Vec3& f = p.force[i];
      last_dv_[3 * i] = x[3 * i] - (u.vx - kicked * f.x * u.inv_mass);
      last_dv_[3 * i + 1] = x[3 * i + 1] - (u.vy - kicked * f.y * u.inv_mass);
      last_dv_[3 * i + 2] = x[3 * i + 2] - (u.vz - kicked * f.z * u.inv_mass);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    Body& u = p.body[i];
    if (with_stress) {
      // Backward Euler also removes (1/2) m |v' - v|^2: dissipation of the scheme.
      const double dx = x[3 * i] - u.vx, dy = x[3 * i + 1] - u.vy, dz = x[3 * i + 2] - u.vz;
      stats.dissipation += 0.5 * u.mass * (dx * dx + dy * dy + dz * dz);
    }
    u.vx = x[3 * i];
    u.vy = x[3 * i + 1];
    u.vz = x[3 * i + 2];
  }
}

}  // namespace grains
