#pragma once
// Velocity Verlet for translation and rotation of spheres (no orientation is tracked: a
// sphere's contact law needs only its spin). A step is kick(dt/2), drift(dt), forces,
// kick(dt/2); forces therefore see the half-step velocities, as in LAMMPS nve/sphere.
#include "core/simd.hpp"
#include "state/half_kick.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

struct DriftResult {
  double max_displacement = 0;  // largest non-affine displacement since the neighbour build
  bool finite = true;           // false when a position or velocity became NaN/inf
};

// Each function has a portable loop and an AVX-512 one (one particle per register, the same
// operations: the same bits); `path` picks, by default as GRAINS_SIMD says (core/simd.hpp).
// With several threads, `rows` (threads + 1 increasing bounds, or null for equal ranges) gives
// each thread its particles: the contact loop's ranges (ContactForces::thread_rows), so that a
// thread moves the particles whose forces it writes out and their records stay in its cache.

// v += F/m * h, w += T/I * h
void kick(ParticleState& p, double h, int threads, SimdPath path = default_simd_path(),
          const std::int32_t* rows = nullptr);

// x += v dt, wraps through the Lees-Edwards boundaries (the box offset must already be at
// t + dt), and accumulates the displacement relative to the affine flow u = shear_rate * y.
DriftResult drift(ParticleState& p, const LeesEdwardsBox& box, double dt, int threads,
                  SimdPath path = default_simd_path(), const std::int32_t* rows = nullptr);

// kick(p, h) then drift(p, box, dt) in one pass over the particles: the same operations in the
// same order, so the same bits, with the particle records read once instead of twice.
DriftResult kick_drift(ParticleState& p, const LeesEdwardsBox& box, double h, double dt, int threads,
                       SimdPath path = default_simd_path(), const std::int32_t* rows = nullptr);

}  // namespace grains
