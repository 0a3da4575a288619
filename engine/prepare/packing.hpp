#pragma once
// Bidisperse (polydisperse) packings at a target volume fraction, reproducible from a seed:
// random insertion with radii shrunk to an initial volume fraction, then frictionless growth
// to full size in the final box and a relaxation, integrated with the scene's own contact
// law (friction off) and neighbour list, at a time step of its own (t_c / 465, 0.01 for k = 1)
// whatever the run's: runs that differ only in dt start from the same packing.
#include "scene/scene.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

struct PackingReport {
  long steps = 0;
  double max_overlap_ratio = 0;  // at the end of relaxation
  double kinetic_energy = 0;
};

PackingReport generate_packing(const Scene& scene, ParticleState& p, LeesEdwardsBox& box, int threads);

}  // namespace grains
