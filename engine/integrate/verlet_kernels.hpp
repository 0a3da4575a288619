#pragma once
// The contract between the integrator (velocity_verlet.cpp, portable) and its AVX-512 loops
// (velocity_verlet_avx512.cpp, compiled with -mavx512f -mavx512dq -mavx512vl and entered only
// when the CPU has them). Plain data only, as in forces/pair_loop.hpp: the AVX-512 translation
// unit must not instantiate inline code that the portable ones share.
#include <cstddef>

#include "core/vec3.hpp"
#include "state/particles.hpp"

namespace grains::verlet {

struct Move {
  Body* body;
  Vec3* displacement;
  const Vec3* force;
  const Vec3* torque;
  double h;                  // half kick: v += h F / m, w += h T / I
  double dt, shear_rate;     // drift
  double lx, ly, lz;         // a particle outside [0, L) after the drift is wrapped by:
  void (*wrap)(Body& b, const void* box);
  const void* box;
};

struct Moved {
  double max2 = 0;     // largest squared non-affine displacement of the finite particles
  bool finite = true;  // false when a position or displacement is no longer finite
};

#if defined(__x86_64__) || defined(__i386__)
// Particles [begin, end): the same operations as kick_one and drift_one, in the same order.
void avx512_kick(const Move& m, std::size_t begin, std::size_t end);
Moved avx512_drift(const Move& m, std::size_t begin, std::size_t end);
Moved avx512_kick_drift(const Move& m, std::size_t begin, std::size_t end);
#endif

}  // namespace grains::verlet
