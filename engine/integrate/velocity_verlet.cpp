#include "integrate/velocity_verlet.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

namespace {
inline void kick_one(Body& b, const Vec3& f, const Vec3& t, double h) {
  const double hm = h * b.inv_mass, hi = h * b.inv_inertia;
  b.vx += hm * f.x;
  b.vy += hm * f.y;
  b.vz += hm * f.z;
  b.wx += hi * t.x;
  b.wy += hi * t.y;
  b.wz += hi * t.z;
}

// Moves one particle; false when it is no longer finite. d2: its squared non-affine displacement.
inline bool drift_one(Body& q, Vec3& disp, const LeesEdwardsBox& box, double gdot, double dt, double& d2) {
  disp.x += (q.vx - gdot * q.y) * dt;
  disp.y += q.vy * dt;
  disp.z += q.vz * dt;
  q.x += q.vx * dt;
  q.y += q.vy * dt;
  q.z += q.vz * dt;
  d2 = dot(disp, disp);
  if (!(d2 < 1e300) || !std::isfinite(q.x + q.y + q.z)) return false;
  if (q.y >= box.ly || q.y < 0 || q.x >= box.lx || q.x < 0 || q.z >= box.lz || q.z < 0)
    box.wrap(q.x, q.y, q.z, q.vx);
  return true;
}

template <bool kKick>
DriftResult move(ParticleState& p, const LeesEdwardsBox& box, double h, double dt, int threads) {
  const std::size_t n = p.size();
  Body* __restrict b = p.body.data();
  Vec3* __restrict disp = p.displacement.data();
  const Vec3* __restrict f = p.force.data();
  const Vec3* __restrict t = p.torque.data();
  const double gdot = box.shear_rate;
  double max2 = 0;
  bool finite = true;
#pragma omp parallel for num_threads(threads) schedule(static) reduction(max : max2) reduction(&& : finite) if (threads > 1)
  for (std::size_t i = 0; i < n; ++i) {
    if constexpr (kKick) kick_one(b[i], f[i], t[i], h);
    double d2;
    if (!drift_one(b[i], disp[i], box, gdot, dt, d2)) {
      finite = false;
      continue;
    }
    max2 = std::max(max2, d2);
  }
  return {std::sqrt(max2), finite};
}
}  // namespace

void kick(ParticleState& p, double h, int threads) {
  const std::size_t n = p.size();
  Body* __restrict b = p.body.data();
  const Vec3* __restrict f = p.force.data();
  const Vec3* __restrict t = p.torque.data();
#pragma omp parallel for num_threads(threads) schedule(static) if (threads > 1)
  for (std::size_t i = 0; i < n; ++i) kick_one(b[i], f[i], t[i], h);
}

DriftResult drift(ParticleState& p, const LeesEdwardsBox& box, double dt, int threads) {
  return move<false>(p, box, 0.0, dt, threads);
}

DriftResult kick_drift(ParticleState& p, const LeesEdwardsBox& box, double h, double dt, int threads) {
  return move<true>(p, box, h, dt, threads);
}

}  // namespace grains
