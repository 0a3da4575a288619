#pragma once
// Small systems for tests: scenes built in code and configurations placed by hand.
#include <cmath>
#include <numbers>

#include "core/random.hpp"
#include "scene/scene.hpp"
#include "simulation.hpp"

namespace grains::testing {

// A scene struct filled directly (no file): dry frictional Hookean spheres, fixed volume.
inline Scene basic_scene(double friction = 0.5, double restitution = 0.5, double dt = 0.01, double shear_rate = 0.0) {
  Scene s;
  s.particles.count = 2;
  s.particles.radii = {1.0, 1.4};
  s.particles.number_fractions = {0.5, 0.5};
  s.particles.seed = 1;
  s.contact.stiffness = 1.0;
  s.contact.friction = friction;
  s.contact.restitution = restitution;
  s.protocol = FixedVolumeSpec{0.5, shear_rate};
  s.run.dt = dt;
  s.run.skin = 0.3;
  s.threads = 1;
  return s;
}

// Appends a particle at rest.
inline void add_particle(ParticleState& p, double x, double y, double z, double r, double density = 1.0) {
  p.add_sphere(x, y, z, r, density, r > 1.2 ? 1 : 0);
}

// n bidisperse spheres at random non-overlapping positions in a cube
// sized for volume fraction phi, with random velocities of scale v.
inline void random_gas(ParticleState& p, LeesEdwardsBox& box, int n, double phi, std::uint64_t seed, double v) {
  Random rng(seed);
  double vs = 0;
  std::vector<double> r(n);
  for (int i = 0; i < n; ++i) {
    r[i] = (i % 2) ? 1.4 : 1.0;
    vs += 4.0 / 3.0 * std::numbers::pi * r[i] * r[i] * r[i];
  }
  const double L = std::cbrt(vs / phi);
  box = LeesEdwardsBox{L, L, L, 0.0, 0.0};
  p = ParticleState{};
  for (int i = 0; i < n; ++i) {
    // Random sequential insertion: no initial overlaps (feasible well below phi ~ 0.3).
    double x, y, z;
    for (int attempt = 0;; ++attempt) {
      x = rng.uniform(0, L); y = rng.uniform(0, L); z = rng.uniform(0, L);
      bool free = true;
      for (int j = 0; j < i && free; ++j) {
        double dvx;
        const Vec3 d = box.minimum_image({x - p.body[j].x, y - p.body[j].y, z - p.body[j].z}, dvx);
        free = dot(d, d) > (r[i] + r[j]) * (r[i] + r[j]);
      }
      if (free || attempt > 100000) break;
    }
    add_particle(p, x, y, z, r[i]);
    Body& b = p.body[i];
    b.vx = v * (2 * rng.uniform() - 1);
    b.vy = v * (2 * rng.uniform() - 1);
    b.vz = v * (2 * rng.uniform() - 1);
  }
}

// Scene for a small dense sheared packing prepared by the engine's own generator.
inline Scene packed_scene(int n, double phi, double shear_rate, std::uint64_t seed = 3, double friction = 0.5) {
  Scene s = basic_scene(friction, 0.5, 0.01, shear_rate);
  s.particles.count = n;
  s.particles.seed = seed;
  s.particles.grow_steps = 4000;
  s.particles.relax_steps = 1000;
  s.protocol.get<FixedVolumeSpec>().phi = phi;
  s.run.transient_strain = 0;
  s.run.measure_strain = 1;
  return s;
}

}  // namespace grains::testing

namespace grains::testing {

inline Scene normal_stress_scene(int n, double sigma_yy, double shear_rate, double start_phi, std::uint64_t seed = 3) {
  Scene s = packed_scene(n, start_phi, shear_rate, seed);
  FixedNormalStressSpec p;  // the default (relative) controller at its default gains
  p.start_phi = start_phi;
  p.shear_rate = shear_rate;
  p.sigma_yy = sigma_yy;
  p.startup_tolerance = 0.05;
  p.startup_max_strain = 2.0;
  s.protocol = p;
  return s;
}

inline Scene shear_stress_scene(int n, double phi, double sigma_xy, double initial_rate, double gain,
                                std::uint64_t seed = 3) {
  Scene s = packed_scene(n, phi, initial_rate, seed);
  FixedShearStressSpec p;
  p.phi = phi;
  p.initial_shear_rate = initial_rate;
  p.sigma_xy = sigma_xy;
  p.gain = gain;
  p.arrest_fraction = 0.01;
  p.arrest_window_strain = 0.2;
  s.protocol = p;
  return s;
}

}  // namespace grains::testing
