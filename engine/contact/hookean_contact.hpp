#pragma once
// The dry contact law of MODEL.md §3 as a pure kernel: Hookean normal spring with per-pair
// viscous damping set by the restitution coefficient, a tangential spring (history) with
// tangential damping and a Coulomb cap, and the torques. One lever arm, the radius r, is used
// both for the contact-point velocity and for the torque, so the tangential restitution of a
// sticking impact equals the normal one (LAMMPS mixes r and r - delta/2; see docs/validation.md).
#include <cmath>
#include <numbers>

#include "core/vec3.hpp"

namespace grains {

struct HookeanContact {
  double kn = 1.0;                  // normal stiffness k
  double kt = 2.0 / 7.0;            // tangential stiffness k_t
  double friction = 0.5;            // Coulomb coefficient mu_p
  double damping_coeff = 0.0;       // alpha: eta_n = alpha * sqrt(m_eff * kn)
  double tangential_damping = 2.0 / 7.0;  // eta_t / eta_n

  // alpha = 2 (-ln e) / sqrt(pi^2 + ln^2 e): the damping ratio that gives restitution e
  // for a linear spring-dashpot whose contact ends when the overlap returns to zero.
  static double damping_for_restitution(double e) {
    if (e >= 1.0) return 0.0;
    const double l = std::log(e);
    return -2.0 * l / std::sqrt(std::numbers::pi * std::numbers::pi + l * l);
  }

  static HookeanContact make(double stiffness, double friction, double restitution,
                             double kt_ratio = 2.0 / 7.0, double eta_t_ratio = 2.0 / 7.0) {
    HookeanContact c;
    c.kn = stiffness;
    c.kt = kt_ratio * stiffness;
    c.friction = friction;
    c.damping_coeff = damping_for_restitution(restitution);
    c.tangential_damping = eta_t_ratio;
    return c;
  }

  double normal_damping(double meff) const { return damping_coeff * std::sqrt(meff * kn); }
};

// One pair evaluation. d = x_i - x_j (minimum image), vij = v_i - v_j (with the Lees-Edwards
// correction), wi/wj spins. xi is the pair's tangential spring, oriented i -> j; it is updated
// in place and reset to zero when the pair is not in contact. Returns true when in contact and
// writes the force on i (the force on j is -f) and the torques on i and j.
struct ContactForce {
  Vec3 force;     // on i
  Vec3 torque_i;  // on i
  Vec3 torque_j;  // on j
};

inline bool hookean_contact(const HookeanContact& c, double dt, const Vec3& d, double dist2,
                            const Vec3& vij, const Vec3& wi, const Vec3& wj, double ri, double rj,
                            double mi, double mj, Vec3& xi, ContactForce& out) {
  const double sum_r = ri + rj;
  if (dist2 >= sum_r * sum_r) {
    xi = Vec3{};
    return false;
  }
  const double dist = std::sqrt(dist2);
  const double inv_dist = 1.0 / dist;
  const Vec3 n = d * inv_dist;
  const double delta = sum_r - dist;
  const double vn = dot(vij, n);
  const double meff = mi * mj / (mi + mj);
  const double eta_n = c.normal_damping(meff);
  const double eta_t = c.tangential_damping * eta_n;
  const double fn = c.kn * delta - eta_n * vn;

  // Relative velocity of the contact points, tangential part.
  const Vec3 vt = vij - vn * n - cross(ri * wi + rj * wj, n);

  // Keep the spring in the tangent plane, then accumulate the slip.
  xi -= dot(xi, n) * n;
  xi += dt * vt;
  Vec3 ft = -c.kt * xi - eta_t * vt;
  const double ft2 = dot(ft, ft);
  const double fcrit = c.friction * std::fabs(fn);
  if (ft2 > fcrit * fcrit) {
    // Sliding: cap |F_t| at mu_p |F_n| and set the spring to what that force implies.
    const double scale = fcrit / std::sqrt(ft2);
    ft *= scale;
    xi = (-1.0 / c.kt) * (ft + eta_t * vt);
  }
  out.force = fn * n + ft;
  const Vec3 nxft = cross(n, ft);
  out.torque_i = -ri * nxft;
  out.torque_j = -rj * nxft;
  return true;
}

}  // namespace grains
