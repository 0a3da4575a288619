#include "prepare/packing.hpp"

#include <algorithm>
#include <cmath>

#include "forces/contact_forces.hpp"
#include "core/random.hpp"
#include "integrate/velocity_verlet.hpp"
#include "neighbor/neighbor_list.hpp"
#include "observables/stress.hpp"

namespace grains {

PackingReport generate_packing(const Scene& scene, ParticleState& p, LeesEdwardsBox& box, int threads) {
  const auto L = scene.box_lengths();
  box = LeesEdwardsBox{L[0], L[1], L[2], 0.0, 0.0};
  const int n = scene.particles.count;
  p.resize(n);

  // Species assignment: exact counts, shuffled with the scene's seed.
  Random rng(scene.particles.seed);
  std::vector<int> species;
  const std::vector<int> counts = scene.species_counts();
  for (std::size_t s = 0; s < counts.size(); ++s) species.insert(species.end(), counts[s], static_cast<int>(s));
  for (int i = n - 1; i > 0; --i) {
    const int j = static_cast<int>(rng.bits() % static_cast<std::uint64_t>(i + 1));
    std::swap(species[i], species[j]);
  }
  std::vector<double> final_radius(n);
  for (int i = 0; i < n; ++i) {
    p.id[i] = i;
    p.species[i] = species[i];
    final_radius[i] = scene.particles.radii[species[i]];
    p.set_sphere(i, final_radius[i], scene.particles.density);  // mass of the final sphere
    Body& b = p.body[i];
    b.x = rng.uniform(0, box.lx);
    b.y = rng.uniform(0, box.ly);
    b.z = rng.uniform(0, box.lz);
    b.vx = b.vy = b.vz = b.wx = b.wy = b.wz = 0;
  }

  const long grow = scene.particles.grow_steps, relax = scene.particles.relax_steps;
  const double lambda0 = grow > 0 ? std::cbrt(scene.particles.initial_phi / scene.protocol.packing_phi()) : 1.0;
  auto set_scale = [&](double lambda) {
    for (int i = 0; i < n; ++i) p.body[i].radius = lambda * final_radius[p.id[i]];
  };
  set_scale(lambda0);

  const HookeanContact law = HookeanContact::make(scene.contact.stiffness, 0.0, scene.contact.restitution,
                                                  scene.contact.tangential_stiffness_ratio,
                                                  scene.contact.tangential_damping_ratio);
  NeighborList list;
  list.skin = scene.run.skin;
  ContactForces forces;
  ContactStepStats stats;
  // The growth is dry and frictionless whatever the scene, at its own time step t_c/465 (0.01
  // for k = 1, the reference preparation), not the run's: a tiny dt (explicit lubrication) would
  // grow the packing in too short a time and a large one in too long a time, and a wet packing
  // keeps its preparation's overlaps for longer than a run (their relaxation rate is
  // k h_min / kappa), so runs that differ in dt must start from the same packing.
  const double dt = contact_time_step_limits(scene).contact_time / 465.0;
  list.build(p, box, threads);
  forces.compute(p, box, list, law, dt, threads, false, stats);
  double max_radius_at_build = list.max_radius();
  double lambda = lambda0;

  PackingReport report;
  const long total = grow + relax;
  for (long s = 0; s < total; ++s) {
    kick(p, 0.5 * dt, threads);
    const DriftResult dr = drift(p, box, dt, threads);
    if (s < grow) {
      lambda = lambda0 + (1.0 - lambda0) * static_cast<double>(s + 1) / grow;
      set_scale(lambda);
    }
    // Growth uses skin like displacement does: every gap shrinks by at most 2 (r_max - r_max,build).
    double max_radius_now = 0;
    for (const Body& b : p.body) max_radius_now = std::max(max_radius_now, b.radius);
    const double growth = max_radius_now - max_radius_at_build;
    if (list.needs_rebuild(dr.max_displacement + growth, box)) {
      list.build(p, box, threads);
      max_radius_at_build = list.max_radius();
    }
    forces.compute(p, box, list, law, dt, threads, false, stats);
    kick(p, 0.5 * dt, threads);
    // Overdamp the growth: random insertion leaves large overlaps whose energy must go.
    if (s < grow) {
      const double keep = 0.99;
      for (Body& b : p.body) {
        b.vx *= keep; b.vy *= keep; b.vz *= keep;
      }
    }
    ++report.steps;
  }
  set_scale(1.0);
  // A short preparation can leave deep overlaps from the growth: relax further (frictionless,
  // damped) until the deepest is below kMaxPreparedOverlap of the smaller radius, or give up
  // after kExtraRelaxChunks chunks (dense jammed states keep overlaps of order phi - phi_J).
  constexpr double kMaxPreparedOverlap = 0.2;
  constexpr int kExtraRelaxChunks = 50;
  for (int chunk = 0; chunk < kExtraRelaxChunks && stats.max_overlap_ratio > kMaxPreparedOverlap; ++chunk) {
    for (int s = 0; s < 1000; ++s) {
      kick(p, 0.5 * dt, threads);
      const DriftResult dr = drift(p, box, dt, threads);
      if (list.needs_rebuild(dr.max_displacement, box)) list.build(p, box, threads);
      forces.compute(p, box, list, law, dt, threads, false, stats);
      kick(p, 0.5 * dt, threads);
      for (Body& b : p.body) {
        b.vx *= 0.99; b.vy *= 0.99; b.vz *= 0.99;
      }
      ++report.steps;
    }
  }
  report.max_overlap_ratio = stats.max_overlap_ratio;
  report.kinetic_energy = kinetic_energy(p, box).translational;
  // Friction starts from an unloaded spring: the frictionless history has no meaning.
  for (Vec3& h : list.history) h = Vec3{};
  return report;
}

}  // namespace grains
