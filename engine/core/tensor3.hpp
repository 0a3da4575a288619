#pragma once
// A 3x3 tensor as nine numbers, row-major (t[3*a+b]); the virial sums of the pair loop and of
// lubrication, and the stress, are of this type. The pair virial is accumulated by the two
// functions below in every scalar loop (the AVX-512 kernels do the same sums lane-wise).
#include <array>

#include "core/vec3.hpp"

namespace grains {

using Tensor3 = std::array<double, 9>;

// virial += d (x) f: row index a component of the separation d = x_i - x_j, column one of the
// force f on i.
inline void add_pair_virial(double* virial, const Vec3& d, const Vec3& f) {
  const double dd[3] = {d.x, d.y, d.z}, ff[3] = {f.x, f.y, f.z};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) virial[3 * r + c] += dd[r] * ff[c];
}

// The same pair's term split half to each of its particles (per-particle stress).
inline void split_pair_virial(double* virial_i, double* virial_j, const Vec3& d, const Vec3& f) {
  const double dd[3] = {d.x, d.y, d.z}, ff[3] = {f.x, f.y, f.z};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      const double w = 0.5 * (dd[r] * ff[c]);
      virial_i[3 * r + c] += w;
      virial_j[3 * r + c] += w;
    }
}

}  // namespace grains
