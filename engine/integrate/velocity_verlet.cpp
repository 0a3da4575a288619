#include "integrate/velocity_verlet.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

void kick(ParticleState& p, double h, int threads) {
  const std::size_t n = p.size();
  Body* __restrict b = p.body.data();
  const Vec3* __restrict f = p.force.data();
  const Vec3* __restrict t = p.torque.data();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const double hm = h * b[i].inv_mass, hi = h * b[i].inv_inertia;
    b[i].vx += hm * f[i].x;
    b[i].vy += hm * f[i].y;
    b[i].vz += hm * f[i].z;
    b[i].wx += hi * t[i].x;
    b[i].wy += hi * t[i].y;
    b[i].wz += hi * t[i].z;
  }
}

DriftResult drift(ParticleState& p, const LeesEdwardsBox& box, double dt, int threads) {
  const std::size_t n = p.size();
  Body* __restrict b = p.body.data();
  Vec3* __restrict disp = p.displacement.data();
  const double gdot = box.shear_rate;
  double max2 = 0;
  bool finite = true;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(max : max2) reduction(&& : finite)
  for (std::size_t i = 0; i < n; ++i) {
    Body& q = b[i];
    disp[i].x += (q.vx - gdot * q.y) * dt;
    disp[i].y += q.vy * dt;
    disp[i].z += q.vz * dt;
    q.x += q.vx * dt;
    q.y += q.vy * dt;
    q.z += q.vz * dt;
    const double d2 = dot(disp[i], disp[i]);
    if (!(d2 < 1e300) || !std::isfinite(q.x + q.y + q.z)) {
      finite = false;
      continue;
    }
    if (q.y >= box.ly || q.y < 0 || q.x >= box.lx || q.x < 0 || q.z >= box.lz || q.z < 0)
      box.wrap(q.x, q.y, q.z, q.vx);
    max2 = std::max(max2, d2);
  }
  return {std::sqrt(max2), finite};
}

}  // namespace grains
