#include "observables/stress.hpp"

namespace grains {

StressTensor pair_stress(const Tensor3& virial, double volume) {
  StressTensor s;
  for (int k = 0; k < 9; ++k) s.sigma[k] = -virial[k] / volume;
  return s;
}

StressTensor kinetic_stress(const ParticleState& p, const LeesEdwardsBox& box, int threads) {
  double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0;
  const std::size_t n = p.size();
#pragma omp parallel for num_threads(threads) reduction(+ : s00, s01, s02, s11, s12, s22)
  for (std::size_t i = 0; i < n; ++i) {
    const Body& b = p.body[i];
    const double ux = b.vx - box.shear_rate * b.y, uy = b.vy, uz = b.vz;
    s00 += b.mass * ux * ux;
    s01 += b.mass * ux * uy;
    s02 += b.mass * ux * uz;
    s11 += b.mass * uy * uy;
    s12 += b.mass * uy * uz;
    s22 += b.mass * uz * uz;
  }
  const double iv = -1.0 / box.volume();
  StressTensor s;
  s.sigma = {s00 * iv, s01 * iv, s02 * iv, s01 * iv, s11 * iv, s12 * iv, s02 * iv, s12 * iv, s22 * iv};
  return s;
}

KineticEnergy kinetic_energy(const ParticleState& p, const LeesEdwardsBox& box) {
  KineticEnergy e;
  for (const Body& b : p.body) {
    const double ux = b.vx - box.shear_rate * b.y;
    e.translational += 0.5 * b.mass * (ux * ux + b.vy * b.vy + b.vz * b.vz);
    e.rotational += 0.5 / b.inv_inertia * (b.wx * b.wx + b.wy * b.wy + b.wz * b.wz);
  }
  return e;
}

}  // namespace grains
