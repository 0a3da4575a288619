#include "state/particles.hpp"

#include <cmath>
#include <numbers>

namespace grains {

void ParticleState::set_sphere(std::size_t i, double radius, double density) {
  Body& b = body[i];
  b.radius = radius;
  b.mass = density * 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  b.inv_mass = 1.0 / b.mass;
  b.inv_inertia = 1.0 / (0.4 * b.mass * radius * radius);
}

std::size_t ParticleState::add_sphere(double x, double y, double z, double radius, double density,
                                      std::int32_t sp) {
  const std::size_t i = size();
  body.push_back(Body{});
  force.push_back({});
  torque.push_back({});
  displacement.push_back({});
  id.push_back(static_cast<std::int32_t>(i));
  species.push_back(sp);
  set_sphere(i, radius, density);
  Body& b = body[i];
  b.x = x;
  b.y = y;
  b.z = z;
  b.vx = b.vy = b.vz = b.wx = b.wy = b.wz = 0;
  return i;
}

namespace {
template <class T, class S>
void apply(std::vector<T>& v, const std::vector<std::int32_t>& order, S& scratch) {
  scratch.resize(v.size());
  for (std::size_t k = 0; k < order.size(); ++k) scratch[k] = v[order[k]];
  v.swap(scratch);
}
}  // namespace

void ParticleState::permute(const std::vector<std::int32_t>& order) {
  apply(body, order, scratch_body_);
  apply(force, order, scratch_vec_);
  apply(torque, order, scratch_vec_);
  apply(displacement, order, scratch_vec_);
  apply(id, order, scratch_int_);
  apply(species, order, scratch_int_);
}

double ParticleState::solid_volume() const {
  double v = 0;
  for (const Body& b : body) v += 4.0 / 3.0 * std::numbers::pi * b.radius * b.radius * b.radius;
  return v;
}

}  // namespace grains
