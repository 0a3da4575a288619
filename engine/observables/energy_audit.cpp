#include "observables/energy_audit.hpp"

#include <algorithm>
#include <cmath>

#include "forces/observed_pair_loop.hpp"

namespace grains {

void EnergyAudit::Observer::contact(std::size_t k, std::int32_t i, std::int32_t j, const Vec3& d, double r2,
                                    const Vec3& v, const ContactForce& cf, const Vec3& xi_old) {
  const Body& a = p.body[i];
  const Body& b = p.body[j];
  const Vec3 n = d * (1.0 / std::sqrt(r2));
  const double vn = dot(v, n);
  const double meff = a.mass * b.mass / (a.mass + b.mass);
  normal += law.normal_damping(meff) * vn * vn * dt;
  const double fn = dot(cf.force, n);
  const Vec3 ft = cf.force - fn * n;
  const Vec3 vt = v - vn * n - cross(a.radius * a.spin() + b.radius * b.spin(), n);
  const Vec3& xi_new = list.history[k];
  tangential += -dot(ft, vt) * dt - 0.5 * law.kt * (dot(xi_new, xi_new) - dot(xi_old, xi_old));
}

void EnergyAudit::contact_forces(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
                                 const HookeanContact& law, double dt, ContactStepStats& stats) {
  Observer dissipation = observer(p, list, law, dt);
  observed_pair_loop(p, box, list, law, dt, stats, dissipation);
  add(dissipation);
}

void EnergyAudit::add_boundary_work(const ParticleState& p, const LeesEdwardsBox& box, const Tensor3& pair_virial,
                                    double dt) {
  if (!started_) return;
  // gdot V (sigma^pair_yx + sigma^kin_xy) with sigma = -virial/V and sigma^kin = -sum m c c / V.
  double kin_xy = 0;
  for (const Body& b : p.body) kin_xy += b.mass * (b.vx - box.shear_rate * b.y) * b.vy;
  work_ += -box.shear_rate * (pair_virial[3] + kin_xy) * dt;
}

void EnergyAudit::add_volume_work(double f, const Tensor3& pair_virial, const ParticleState& p,
                                  const LeesEdwardsBox& box) {
  if (!started_ || f == 1.0) return;
  // An affine stretch y -> f y changes the pair energy by -(f - 1) sum y_ij F_ij,y to first order.
  (void)p;
  (void)box;
  work_ += -(f - 1.0) * pair_virial[4];
}

double EnergyAudit::energy(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                           const HookeanContact& law) {
  double e = 0;
  for (const Body& b : p.body) {
    const double cx = b.vx - box.shear_rate * b.y;
    e += 0.5 * b.mass * (cx * cx + b.vy * b.vy + b.vz * b.vz) +
         0.5 / b.inv_inertia * (b.wx * b.wx + b.wy * b.wy + b.wz * b.wz);
  }
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Body& a = p.body[list.pair_i[k]];
    const Body& b = p.body[list.pair_j[k]];
    double dvx;
    const Vec3 d = box.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    const double delta = a.radius + b.radius - norm(d);
    if (delta > 0) e += 0.5 * law.kn * delta * delta + 0.5 * law.kt * dot(list.history[k], list.history[k]);
  }
  return e;
}

void EnergyAudit::begin(double energy_now) {
  work_ = normal_ = tangential_ = lubrication_ = 0;
  energy_start_ = energy_now;
  started_ = true;
}

nlohmann::json EnergyAudit::report(double energy_now) const {
  const double dissipation = normal_ + tangential_ + lubrication_;
  const double de = energy_now - energy_start_;
  const double residual = work_ - dissipation - de;
  const double scale = std::max({std::fabs(work_), dissipation, std::fabs(de), 1e-300});
  return {{"boundary_work", work_},
          {"dissipation", dissipation},
          {"dissipation_normal", normal_},
          {"dissipation_tangential", tangential_},
          {"dissipation_lubrication", lubrication_},
          {"energy_change", de},
          {"residual", residual},
          {"relative_residual", residual / scale}};
}

}  // namespace grains
