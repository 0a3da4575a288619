#pragma once
// Particle state, laid out for the contact loop: one 128-byte record per particle holding
// everything a pair evaluation reads (position, radius, velocity, mass, spin), so that a pair
// costs two cache lines per particle. Forces, torques and bookkeeping live in separate arrays.
#include <cstdint>
#include <vector>

#include "core/vec3.hpp"

namespace grains {

struct alignas(64) Body {
  double x, y, z, radius;        // first cache line: what the distance test and
  double vx, vy, vz, mass;       // the normal force need
  double wx, wy, wz, inv_mass;   // second: spin, and the integrator's inverses
  double inv_inertia, pad0, pad1, pad2;

  Vec3 position() const { return {x, y, z}; }
  Vec3 velocity() const { return {vx, vy, vz}; }
  Vec3 spin() const { return {wx, wy, wz}; }
};
static_assert(sizeof(Body) == 128, "Body must stay two cache lines");

struct ParticleState {
  std::vector<Body> body;
  std::vector<Vec3> force;
  std::vector<Vec3> torque;
  std::vector<Vec3> displacement;  // non-affine displacement since the last neighbour build
  std::vector<std::int32_t> id;    // persistent id: creation order, survives sorting
  std::vector<std::int32_t> species;

  std::size_t size() const { return body.size(); }

  void resize(std::size_t n) {
    body.resize(n);
    force.assign(n, Vec3{});
    torque.assign(n, Vec3{});
    displacement.assign(n, Vec3{});
    id.resize(n);
    species.resize(n);
  }

  // Sets radius, mass and their inverses of particle i for a solid sphere of density rho.
  void set_sphere(std::size_t i, double radius, double density);

  // Appends a sphere at rest at (x, y, z) with the next id; returns its index.
  std::size_t add_sphere(double x, double y, double z, double radius, double density, std::int32_t species);

  // Reorders every per-particle array: new index k holds old particle order[k].
  // scratch buffers are kept so the step loop does not allocate.
  void permute(const std::vector<std::int32_t>& order);

  double solid_volume() const;

 private:
  std::vector<Body> scratch_body_;
  std::vector<Vec3> scratch_vec_;
  std::vector<std::int32_t> scratch_int_;
};

}  // namespace grains
