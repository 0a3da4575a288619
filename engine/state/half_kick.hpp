#pragma once
// One particle's half kick of velocity Verlet, v += h F/m, w += h T/I: the arithmetic every path
// that kicks repeats, in this order, so that all of them give the same bits. The integrator's
// kick passes (integrate/) apply it; so does the pair loop's write-out (forces/), as its epilogue
// when the step fuses the kick into that pass. (state/half_kick_avx512.hpp: the same operations
// on a particle's record in registers.)
#include "core/vec3.hpp"
#include "state/particles.hpp"

namespace grains {

inline void kick_one(Body& b, const Vec3& f, const Vec3& t, double h) {
  const double hm = h * b.inv_mass, hi = h * b.inv_inertia;
  b.vx += hm * f.x;
  b.vy += hm * f.y;
  b.vz += hm * f.z;
  b.wx += hi * t.x;
  b.wy += hi * t.y;
  b.wz += hi * t.z;
}

// The half kicks a pass applies to each particle with its new force and torque: `times` kicks of
// h in a row (0: none; 2: this step's second half kick and the next step's first, as two passes
// would apply them).
struct HalfKicks {
  double h = 0;
  int times = 0;
};

}  // namespace grains
