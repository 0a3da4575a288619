#include "lubrication/squeeze_lubrication.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace grains {

double SqueezeLubrication::coefficient(double ri, double rj, double h) const {
  const double a = ri * rj / (ri + rj);
  return 6.0 * std::numbers::pi * p_.viscosity * a * a / std::max(h, p_.h_min);
}

double SqueezeLubrication::explicit_time_step_limit(const LubricationParams& p, double r_min, double density) {
  const double m = density * 4.0 / 3.0 * std::numbers::pi * r_min * r_min * r_min;
  const double meff = 0.5 * m;
  const double a = 0.5 * r_min;
  const double c = 6.0 * std::numbers::pi * p.viscosity * a * a / p.h_min;
  return 2.0 * meff / c;  // explicit damping m dw/dt = -c w is stable for dt < 2 m / c
}

void SqueezeLubrication::collect(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list) {
  li_.clear();
  lj_.clear();
  n_.clear();
  d_.clear();
  c_.clear();
  shift_.clear();
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Body& a = p.body[list.pair_i[k]];
    const Body& b = p.body[list.pair_j[k]];
    double dvx;
    const Vec3 d = box.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    const double dist = norm(d);
    const double h = dist - a.radius - b.radius;
    if (h > p_.h_max) continue;
    const Vec3 n = d * (1.0 / dist);
    li_.push_back(list.pair_i[k]);
    lj_.push_back(list.pair_j[k]);
    n_.push_back(n);
    d_.push_back(d);
    c_.push_back(coefficient(a.radius, b.radius, h));
    shift_.push_back(n.x * dvx);
  }
}

void SqueezeLubrication::add_forces(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                    bool with_stress, LubricationStepStats& stats) {
  collect(p, box, list);
  geometry_valid_ = false;
  stats = LubricationStepStats{};
  stats.pairs = static_cast<long>(li_.size());
  for (std::size_t k = 0; k < li_.size(); ++k) {
    const Body& a = p.body[li_[k]];
    const Body& b = p.body[lj_[k]];
    const Vec3& n = n_[k];
    const double w = n.x * (a.vx - b.vx) + n.y * (a.vy - b.vy) + n.z * (a.vz - b.vz) + shift_[k];
    const Vec3 f = (-c_[k] * w) * n;
    p.force[li_[k]] += f;
    p.force[lj_[k]] -= f;
    stats.dissipation += c_[k] * w * w;  // a power here: the caller multiplies by dt
    if (with_stress) {
      const double dd[3] = {d_[k].x, d_[k].y, d_[k].z}, ff[3] = {f.x, f.y, f.z};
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

void SqueezeLubrication::apply(const Eigen::VectorXd& v, Eigen::VectorXd& out, double dt) const {
  const std::size_t n = static_cast<std::size_t>(v.size() / 3);
  for (std::size_t i = 0; i < n; ++i) {
    const double m = mass_[3 * i] + dt * drag_[i];
    out[3 * i] = m * v[3 * i];
    out[3 * i + 1] = m * v[3 * i + 1];
    out[3 * i + 2] = m * v[3 * i + 2];
  }
  for (std::size_t k = 0; k < li_.size(); ++k) {
    const std::size_t i = 3 * static_cast<std::size_t>(li_[k]), j = 3 * static_cast<std::size_t>(lj_[k]);
    const Vec3& nn = n_[k];
    const double w = nn.x * (v[i] - v[j]) + nn.y * (v[i + 1] - v[j + 1]) + nn.z * (v[i + 2] - v[j + 2]);
    const double s = dt * c_[k] * w;
    out[i] += s * nn.x;
    out[i + 1] += s * nn.y;
    out[i + 2] += s * nn.z;
    out[j] -= s * nn.x;
    out[j + 1] -= s * nn.y;
    out[j + 2] -= s * nn.z;
  }
}

void SqueezeLubrication::implicit_update(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                         double dt, bool with_stress, LubricationStepStats& stats) {
  const std::size_t n = p.size(), dim = 3 * n;
  // The geometry (pairs in range, kappa/h, the block preconditioner) is shared by the second
  // half kick of a step and the first of the next, unless something moved in between.
  if (!geometry_valid_ || dt != geometry_h_ || static_cast<std::size_t>(x_.size()) != dim) {
    collect(p, box, list);
    if (static_cast<std::size_t>(x_.size()) != dim) {
      mass_.resize(dim);
      drag_.resize(n);
      x_.resize(dim);
      b_.resize(dim);
      r_.resize(dim);
      z_.resize(dim);
      q_.resize(dim);
      s_.resize(dim);
      block_inv_.resize(n);
    }
    for (std::size_t i = 0; i < n; ++i) {
      const Body& q = p.body[i];
      mass_[3 * i] = mass_[3 * i + 1] = mass_[3 * i + 2] = q.mass;
      drag_[i] = p_.stokes_drag ? 6.0 * std::numbers::pi * p_.viscosity * q.radius : 0.0;
      block_inv_[i] = Eigen::Matrix3d::Identity() * (q.mass + dt * drag_[i]);
    }
    for (std::size_t k = 0; k < li_.size(); ++k) {
      const Vec3& nn = n_[k];
      const Eigen::Vector3d e(nn.x, nn.y, nn.z);
      const Eigen::Matrix3d nnT = dt * c_[k] * e * e.transpose();
      block_inv_[li_[k]] += nnT;
      block_inv_[lj_[k]] += nnT;
    }
    for (std::size_t i = 0; i < n; ++i) block_inv_[i] = block_inv_[i].inverse().eval();
    // Pairs by particle, for the symmetric Gauss-Seidel preconditioner: lower_ lists for each
    // particle the pairs whose other member comes earlier.
    lower_start_.assign(n + 1, 0);
    for (std::size_t k = 0; k < li_.size(); ++k) ++lower_start_[std::max(li_[k], lj_[k]) + 1];
    for (std::size_t i = 0; i < n; ++i) lower_start_[i + 1] += lower_start_[i];
    lower_pair_.resize(li_.size());
    {
      std::vector<std::int32_t>& fill = fill_;
      fill.assign(lower_start_.begin(), lower_start_.end() - 1);
      for (std::size_t k = 0; k < li_.size(); ++k) lower_pair_[fill[std::max(li_[k], lj_[k])]++] = static_cast<std::int32_t>(k);
    }
    upper_start_.assign(n + 1, 0);
    for (std::size_t k = 0; k < li_.size(); ++k) ++upper_start_[std::min(li_[k], lj_[k]) + 1];
    for (std::size_t i = 0; i < n; ++i) upper_start_[i + 1] += upper_start_[i];
    upper_pair_.resize(li_.size());
    {
      std::vector<std::int32_t>& fill = fill_;
      fill.assign(upper_start_.begin(), upper_start_.end() - 1);
      for (std::size_t k = 0; k < li_.size(); ++k) upper_pair_[fill[std::min(li_[k], lj_[k])]++] = static_cast<std::int32_t>(k);
    }
    sgs_.resize(li_.size());
    for (std::size_t k = 0; k < li_.size(); ++k) sgs_[k] = {static_cast<std::int32_t>(k), dt * c_[k], n_[k].x, n_[k].y, n_[k].z};
    block_inv_flat_.resize(9 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) block_inv_flat_[9 * i + 3 * a + b] = block_inv_[i](a, b);
    geometry_valid_ = true;
    geometry_h_ = dt;
  }
  stats = LubricationStepStats{};
  stats.pairs = static_cast<long>(li_.size());
  // b = M v + dt (drag u_inf - sum_pairs c (n . shift) n), x0 = v.
  for (std::size_t i = 0; i < n; ++i) {
    const Body& q = p.body[i];
    x_[3 * i] = q.vx;
    x_[3 * i + 1] = q.vy;
    x_[3 * i + 2] = q.vz;
    b_[3 * i] = q.mass * q.vx + dt * drag_[i] * box.shear_rate * q.y;
    b_[3 * i + 1] = q.mass * q.vy;
    b_[3 * i + 2] = q.mass * q.vz;
  }
  for (std::size_t k = 0; k < li_.size(); ++k) {
    const std::size_t i = li_[k], j = lj_[k];
    const Vec3& nn = n_[k];
    const double s = -dt * c_[k] * shift_[k];
    b_[3 * i] += s * nn.x;
    b_[3 * i + 1] += s * nn.y;
    b_[3 * i + 2] += s * nn.z;
    b_[3 * j] -= s * nn.x;
    b_[3 * j + 1] -= s * nn.y;
    b_[3 * j + 2] -= s * nn.z;
  }
  // Symmetric block Gauss-Seidel, M = (D + L) D^-1 (D + U) with 3x3 particle blocks D and the
  // rank-one pair blocks A_ij = -dt c n n^T: a forward and a backward sweep.
  const double* __restrict inv = block_inv_flat_.data();
  auto precondition = [&](const Eigen::VectorXd& in, Eigen::VectorXd& out_vec) {
    double* __restrict out = out_vec.data();
    const double* __restrict r = in.data();
    auto sweep_pairs = [&](const std::int32_t* start, const std::int32_t* entries, std::size_t i, double acc[3]) {
      for (std::int32_t q = start[i]; q < start[i + 1]; ++q) {
        const SgsEntry& e = sgs_[entries[q]];
        const std::size_t o = 3 * static_cast<std::size_t>(li_[e.pair] == static_cast<std::int32_t>(i) ? lj_[e.pair] : li_[e.pair]);
        const double w = e.hc * (e.nx * out[o] + e.ny * out[o + 1] + e.nz * out[o + 2]);
        acc[0] += w * e.nx;
        acc[1] += w * e.ny;
        acc[2] += w * e.nz;
      }
    };
    for (std::size_t i = 0; i < n; ++i) {
      double acc[3] = {r[3 * i], r[3 * i + 1], r[3 * i + 2]};
      sweep_pairs(lower_start_.data(), lower_pair_.data(), i, acc);
      const double* m = inv + 9 * i;
      out[3 * i] = m[0] * acc[0] + m[1] * acc[1] + m[2] * acc[2];
      out[3 * i + 1] = m[3] * acc[0] + m[4] * acc[1] + m[5] * acc[2];
      out[3 * i + 2] = m[6] * acc[0] + m[7] * acc[1] + m[8] * acc[2];
    }
    // out holds y = (D+L)^-1 in; the backward sweep solves (D+U) z = D y:
    // z_i = y_i + D_i^-1 sum over later neighbours o of dt c n (n . z_o).
    for (std::size_t i = n; i-- > 0;) {
      double acc[3] = {0, 0, 0};
      sweep_pairs(upper_start_.data(), upper_pair_.data(), i, acc);
      const double* m = inv + 9 * i;
      out[3 * i] += m[0] * acc[0] + m[1] * acc[1] + m[2] * acc[2];
      out[3 * i + 1] += m[3] * acc[0] + m[4] * acc[1] + m[5] * acc[2];
      out[3 * i + 2] += m[6] * acc[0] + m[7] * acc[1] + m[8] * acc[2];
    }
  };

  // Preconditioned conjugate gradients.
  apply(x_, q_, dt);
  r_ = b_ - q_;
  // Converged when the residual has fallen by `tolerance` from its start: the start is the
  // lubrication force of this half step on the unlubricated velocities (times h), so the
  // velocity error is a fraction `tolerance` of what lubrication changes in one step.
  const double bnorm = std::max(r_.norm(), 1e-300);
  precondition(r_, z_);
  s_ = z_;
  double rz = r_.dot(z_);
  int it = 0;
  double res = r_.norm() / bnorm;
  while (res > p_.tolerance && it < p_.max_iterations) {
    apply(s_, q_, dt);
    const double alpha = rz / s_.dot(q_);
    x_ += alpha * s_;
    r_ -= alpha * q_;
    res = r_.norm() / bnorm;
    ++it;
    if (res <= p_.tolerance) break;
    precondition(r_, z_);
    const double rz_new = r_.dot(z_);
    s_ = z_ + (rz_new / rz) * s_;
    rz = rz_new;
  }
  stats.iterations = it;
  stats.residual = res;

  // The lubrication force that acted, for the stress: F_i = -c (n . (v'_i - v'_j + shift)) n.
  for (std::size_t k = 0; k < li_.size(); ++k) {
    const std::size_t i = 3 * static_cast<std::size_t>(li_[k]), j = 3 * static_cast<std::size_t>(lj_[k]);
    const Vec3& nn = n_[k];
    const double w = nn.x * (x_[i] - x_[j]) + nn.y * (x_[i + 1] - x_[j + 1]) + nn.z * (x_[i + 2] - x_[j + 2]) + shift_[k];
    stats.dissipation += dt * c_[k] * w * w;
    if (with_stress) {
      const Vec3 f = (-c_[k] * w) * nn;
      const double dd[3] = {d_[k].x, d_[k].y, d_[k].z}, ff[3] = {f.x, f.y, f.z};
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) stats.virial[3 * r + c] += dd[r] * ff[c];
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    Body& q = p.body[i];
    // Backward Euler also removes (1/2) m |v' - v|^2: dissipation of the scheme.
    const double dx = x_[3 * i] - q.vx, dy = x_[3 * i + 1] - q.vy, dz = x_[3 * i + 2] - q.vz;
    stats.dissipation += 0.5 * q.mass * (dx * dx + dy * dy + dz * dz);
    q.vx = x_[3 * i];
    q.vy = x_[3 * i + 1];
    q.vz = x_[3 * i + 2];
  }
}

}  // namespace grains
