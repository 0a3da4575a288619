#include "lubrication/tangential_lubrication.hpp"

#include "lubrication/conjugate_gradient.hpp"
#include "lubrication/squeeze_law.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/sym3.hpp"

namespace grains {

void TangentialLubrication::collect(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list) {
  pairs_.clear();
  const std::size_t np = list.size();
  for (std::size_t k = 0; k < np; ++k) {
    const std::int32_t i = list.pair_i[k], j = list.pair_j[k];
    const Body& a = p.body[i];
    const Body& b = p.body[j];
    double dvx = 0;
    const Vec3 d = box.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    const double reach = a.radius + b.radius + p_.h_max;
    const double r2 = dot(d, d);
    if (r2 > reach * reach) continue;
    const double dist = std::sqrt(r2);
    const double gap = dist - a.radius - b.radius;
    if (gap > p_.h_max) continue;
    const LogOrderCoefficients c =
        log_order_coefficients(p_.viscosity, a.radius, b.radius, std::max(gap, p_.h_min));
    pairs_.push_back({i, j, (1.0 / dist) * d, d, dvx, c});
  }
}

double TangentialLubrication::apply(const double* __restrict x, double* __restrict out) const {
  const std::size_t n = mass_.size();
  double xax = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double* v = x + 6 * i;
    double* o = out + 6 * i;
    for (int c = 0; c < 3; ++c) {
      o[c] = mass_[i] * v[c];
      o[3 + c] = inertia_[i] * v[3 + c];
      xax += mass_[i] * v[c] * v[c] + inertia_[i] * v[3 + c] * v[3 + c];
    }
  }
  for (const Pair& e : pairs_) {
    const double* vi = x + 6 * static_cast<std::size_t>(e.i);
    const double* vj = x + 6 * static_cast<std::size_t>(e.j);
    const Vec3 u{vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]};
    const Vec3 wi{vi[3], vi[4], vi[5]}, wj{vj[3], vj[4], vj[5]};
    const LogOrderForces f = log_order_forces(e.c, e.n, u, wi, wj);
    // R_t x is minus the forces; the pair's share of x.R_t x is minus its power.
    xax -= h_ * (dot(f.f_i, u) + dot(f.t_i, wi) + dot(f.t_j, wj));
    double* oi = out + 6 * static_cast<std::size_t>(e.i);
    double* oj = out + 6 * static_cast<std::size_t>(e.j);
    const double fi[3] = {f.f_i.x, f.f_i.y, f.f_i.z}, ti[3] = {f.t_i.x, f.t_i.y, f.t_i.z},
                 tj[3] = {f.t_j.x, f.t_j.y, f.t_j.z};
    for (int c = 0; c < 3; ++c) {
      oi[c] -= h_ * fi[c];
      oj[c] += h_ * fi[c];
      oi[3 + c] -= h_ * ti[c];
      oj[3 + c] -= h_ * tj[c];
    }
  }
  return xax;
}

double TangentialLubrication::precondition(const double* __restrict r, double* __restrict z) const {
  const std::size_t n = mass_.size();
  double rz = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sym3::mul(&block_inv_[12 * i], r + 6 * i, z + 6 * i);
    sym3::mul(&block_inv_[12 * i + 6], r + 6 * i + 3, z + 6 * i + 3);
    for (int c = 0; c < 6; ++c) rz += r[6 * i + c] * z[6 * i + c];
  }
  return rz;
}

void TangentialLubrication::implicit_update(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                            double h, bool with_stress, LubricationStepStats& stats) {
  collect(p, box, list);
  h_ = h;
  const std::size_t n = p.size(), dim = 6 * n;
  mass_.resize(n);
  inertia_.resize(n);
  block_inv_.resize(12 * n);
  for (auto* v : {&x_, &r_, &z_, &q_, &s_}) v->resize(dim);
  for (std::size_t i = 0; i < n; ++i) {
    const Body& b = p.body[i];
    mass_[i] = b.mass;
    inertia_[i] = 1.0 / b.inv_inertia;
    double* t = &block_inv_[12 * i];
    t[0] = t[3] = t[5] = mass_[i];
    t[1] = t[2] = t[4] = 0;
    t[6] = t[9] = t[11] = inertia_[i];
    t[7] = t[8] = t[10] = 0;
    const double v[6] = {b.vx, b.vy, b.vz, b.wx, b.wy, b.wz};
    std::copy(v, v + 6, &x_[6 * i]);
    std::fill(&r_[6 * i], &r_[6 * i] + 6, 0.0);
  }
  // Residual at the unlubricated velocities: h times the forces they would feel (with the
  // Lees-Edwards jumps); the solve has converged at `tolerance` times its norm.
  for (const Pair& e : pairs_) {
    const double* vi = &x_[6 * static_cast<std::size_t>(e.i)];
    const double* vj = &x_[6 * static_cast<std::size_t>(e.j)];
    const Vec3 u{vi[0] - vj[0] + e.jump, vi[1] - vj[1], vi[2] - vj[2]};
    const LogOrderForces f = log_order_forces(e.c, e.n, u, {vi[3], vi[4], vi[5]}, {vj[3], vj[4], vj[5]});
    double* ri = &r_[6 * static_cast<std::size_t>(e.i)];
    double* rj = &r_[6 * static_cast<std::size_t>(e.j)];
    const double fi[3] = {f.f_i.x, f.f_i.y, f.f_i.z}, ti[3] = {f.t_i.x, f.t_i.y, f.t_i.z},
                 tj[3] = {f.t_j.x, f.t_j.y, f.t_j.z};
    for (int c = 0; c < 3; ++c) {
      ri[c] += h * fi[c];
      rj[c] -= h * fi[c];
      ri[3 + c] += h * ti[c];
      rj[3 + c] += h * tj[c];
    }
    double* bi = &block_inv_[12 * static_cast<std::size_t>(e.i)];
    double* bj = &block_inv_[12 * static_cast<std::size_t>(e.j)];
    sym3::add_transverse(bi, h * e.c.y, e.n.x, e.n.y, e.n.z);
    sym3::add_transverse(bj, h * e.c.y, e.n.x, e.n.y, e.n.z);
    sym3::add_transverse(bi + 6, h * e.c.c_ii, e.n.x, e.n.y, e.n.z);
    sym3::add_transverse(bj + 6, h * e.c.c_jj, e.n.x, e.n.y, e.n.z);
  }
  for (std::size_t i = 0; i < n; ++i) {
    sym3::invert(&block_inv_[12 * i]);
    sym3::invert(&block_inv_[12 * i + 6]);
  }
  double res2 = 0;
  for (std::size_t k = 0; k < dim; ++k) res2 += r_[k] * r_[k];
  const double goal2 = p_.tolerance * p_.tolerance * res2;
  int it = 0;
  if (res2 > 0) {
    struct Ops {
      TangentialLubrication& t;
      std::size_t dim;
      double product(bool first, double beta) {
        if (first)
          t.s_ = t.z_;
        else
          for (std::size_t k = 0; k < dim; ++k) t.s_[k] = t.z_[k] + beta * t.s_[k];
        return t.apply(t.s_.data(), t.q_.data());
      }
      double advance(double alpha) {
        double r2 = 0;
        for (std::size_t k = 0; k < dim; ++k) {
          t.x_[k] += alpha * t.s_[k];
          t.r_[k] -= alpha * t.q_[k];
          r2 += t.r_[k] * t.r_[k];
        }
        return r2;
      }
      double precondition() { return t.precondition(t.r_.data(), t.z_.data()); }
    } ops{*this, dim};
    it = lub::preconditioned_cg(ops, precondition(r_.data(), z_.data()), goal2, p_.max_iterations, res2);
  }
  ++solves_;
  total_iterations_ += it;
  if (with_stress) {
    // The forces that acted (at the solution): their virial, and the energy they dissipated
    // over h plus what backward Euler itself removes, (1/2) m |v' - v|^2 + (1/2) I |w' - w|^2.
    for (const Pair& e : pairs_) {
      const double* vi = &x_[6 * static_cast<std::size_t>(e.i)];
      const double* vj = &x_[6 * static_cast<std::size_t>(e.j)];
      const Vec3 u{vi[0] - vj[0] + e.jump, vi[1] - vj[1], vi[2] - vj[2]};
      const Vec3 wi{vi[3], vi[4], vi[5]}, wj{vj[3], vj[4], vj[5]};
      const LogOrderForces f = log_order_forces(e.c, e.n, u, wi, wj);
      stats.dissipation -= h * (dot(f.f_i, u) + dot(f.t_i, wi) + dot(f.t_j, wj));
      const double dd[3] = {e.d.x, e.d.y, e.d.z}, ff[3] = {f.f_i.x, f.f_i.y, f.f_i.z};
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) stats.virial[3 * a + c] += dd[a] * ff[c];
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    Body& b = p.body[i];
    const double* v = &x_[6 * i];
    if (with_stress) {
      const double dv[6] = {v[0] - b.vx, v[1] - b.vy, v[2] - b.vz, v[3] - b.wx, v[4] - b.wy, v[5] - b.wz};
      stats.dissipation += 0.5 * mass_[i] * (dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]) +
                           0.5 * inertia_[i] * (dv[3] * dv[3] + dv[4] * dv[4] + dv[5] * dv[5]);
    }
    b.vx = v[0];
    b.vy = v[1];
    b.vz = v[2];
    b.wx = v[3];
    b.wy = v[4];
    b.wz = v[5];
  }
}

void TangentialLubrication::add_forces(ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                                       bool with_stress, LubricationStepStats& stats) {
  collect(p, box, list);
  for (const Pair& e : pairs_) {
    const Body& a = p.body[e.i];
    const Body& b = p.body[e.j];
    const Vec3 u{a.vx - b.vx + e.jump, a.vy - b.vy, a.vz - b.vz};
    const Vec3 wi = a.spin(), wj = b.spin();
    const LogOrderForces f = log_order_forces(e.c, e.n, u, wi, wj);
    p.force[e.i] += f.f_i;
    p.force[e.j] -= f.f_i;
    p.torque[e.i] += f.t_i;
    p.torque[e.j] += f.t_j;
    stats.dissipation -= dot(f.f_i, u) + dot(f.t_i, wi) + dot(f.t_j, wj);  // a power: the caller multiplies by dt
    if (with_stress) {
      add_pair_virial(stats.virial.data(), e.d, f.f_i);
    }
  }
}

Eigen::Matrix<double, 12, 12> pair_resistance(const LogOrderCoefficients& c, const Vec3& n, double normal) {
  Eigen::Matrix<double, 12, 12> r;
  for (int k = 0; k < 12; ++k) {
    double e[12] = {};
    e[k] = 1;
    const Vec3 u{e[0] - e[3], e[1] - e[4], e[2] - e[5]};
    const LogOrderForces f = log_order_forces(c, n, u, {e[6], e[7], e[8]}, {e[9], e[10], e[11]});
    const Vec3 fi = f.f_i - normal * dot(n, u) * n;
    const double col[12] = {fi.x, fi.y, fi.z, -fi.x, -fi.y, -fi.z, f.t_i.x, f.t_i.y, f.t_i.z, f.t_j.x, f.t_j.y, f.t_j.z};
    for (int row = 0; row < 12; ++row) r(row, k) = -col[row];
  }
  return r;
}

double TangentialLubrication::explicit_time_step_limit(const LubricationParams& p, double r_min, double density) {
  // The pair along x at h_min, with the squeeze and normal log terms on the normal relative motion.
  const double m = density * 4.0 / 3.0 * std::numbers::pi * r_min * r_min * r_min;
  const double inertia = 0.4 * m * r_min * r_min;
  const LogOrderCoefficients c = log_order_coefficients(p.viscosity, r_min, r_min, p.h_min);
  const double squeeze = squeeze_coefficient(p.viscosity, 0.5 * r_min, p.h_min) + c.normal;
  const Eigen::Matrix<double, 12, 12> r = pair_resistance(c, Vec3{1, 0, 0}, squeeze);
  Eigen::Matrix<double, 12, 1> s;
  for (int k = 0; k < 12; ++k) s(k) = 1.0 / std::sqrt(k < 6 ? m : inertia);
  const Eigen::Matrix<double, 12, 12> scaled = s.asDiagonal() * (0.5 * (r + r.transpose())) * s.asDiagonal();
  const double top = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>>(scaled).eigenvalues().maxCoeff();
  return 2.0 / top;
}

}  // namespace grains
