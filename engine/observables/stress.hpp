#pragma once
// The one stress routine. Tension-positive Cauchy stress sigma = -(1/V) sum x_ij (x) F_ij over
// pairs (contact part) and -(1/V) sum m (v-u)(v-u) (kinetic part, u = shear_rate*y e_x).
// The paper quotes Sigma_xy = sigma_xy and Sigma_yy = -sigma_yy (positive under shear and
// compression; LAMMPS: Sigma_xy = -P_xy, Sigma_yy = P_yy).
#include <array>

#include "forces/contact_forces.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

struct StressTensor {
  Tensor3 sigma{};  // sigma[3*a+b], tension positive
  double xy() const { return sigma[1]; }                 // Sigma_xy
  double yy() const { return -sigma[4]; }                // Sigma_yy (compressive positive)
  double xx() const { return -sigma[0]; }                // Sigma_xx
  double zz() const { return -sigma[8]; }                // Sigma_zz
  double pressure() const { return -(sigma[0] + sigma[4] + sigma[8]) / 3.0; }
  StressTensor& operator+=(const StressTensor& o) {
    for (int k = 0; k < 9; ++k) sigma[k] += o.sigma[k];
    return *this;
  }
};

// From the pair sum x_ij (x) F_ij that the contact loop accumulates.
StressTensor pair_stress(const Tensor3& virial, double volume);

// Kinetic (streaming-subtracted) stress.
StressTensor kinetic_stress(const ParticleState& p, const LeesEdwardsBox& box, int threads);

struct KineticEnergy {
  double translational = 0;  // of the velocity relative to the imposed flow
  double rotational = 0;
};
KineticEnergy kinetic_energy(const ParticleState& p, const LeesEdwardsBox& box);

}  // namespace grains
