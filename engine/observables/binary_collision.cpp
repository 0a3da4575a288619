#include "observables/binary_collision.hpp"

#include <cmath>

#include "simulation.hpp"

namespace grains {


CollisionResult binary_collision(const Scene& scene, double ri, double rj, double vn0, double vt0, double gap) {
  Scene s = scene;
  s.particles.count = 2;
  s.protocol = FixedVolumeSpec{scene.protocol.packing_phi(), 0.0};
  Simulation sim(s);
  ParticleState& p = sim.particles();
  const double side = 20.0 * (ri + rj) + 10.0;
  sim.box() = LeesEdwardsBox{side, side, side, 0, 0};
  // Species: small and large of the bidisperse default.
  p.add_sphere(0.3 * side, 0.5 * side, 0.5 * side, ri, s.particles.density, ri > 1.2 ? 1 : 0);
  p.add_sphere(0.3 * side + ri + rj + gap, 0.5 * side, 0.5 * side, rj, s.particles.density, rj > 1.2 ? 1 : 0);
  // The centre-of-mass frame is irrelevant; give each half the relative velocity.
  p.body[0].vx = 0.5 * vn0;
  p.body[1].vx = -0.5 * vn0;
  p.body[0].vy = 0.5 * vt0;
  p.body[1].vy = -0.5 * vt0;
  sim.start_from_state();
  auto find = [&](int id) -> const Body& {
    for (std::size_t k = 0; k < p.size(); ++k)
      if (p.id[k] == id) return p.body[k];
    return p.body[0];
  };
  // Normal speed and contact-point relative tangential velocity of j w.r.t. i in the plane.
  auto measure = [&](double& vn, double& vtc) {
    const Body& a = find(0);
    const Body& b = find(1);
    const Vec3 d{b.x - a.x, b.y - a.y, b.z - a.z};
    const Vec3 n = d * (1.0 / norm(d));                  // from i to j
    const Vec3 v{b.vx - a.vx, b.vy - a.vy, b.vz - a.vz};  // v_j - v_i
    vn = dot(v, n);
    const Vec3 t{-n.y, n.x, 0};
    // contact point on i: x_i + r_i n; on j: x_j - r_j n
    const Vec3 ui = a.velocity() + cross(a.spin(), ri * n);
    const Vec3 uj = b.velocity() + cross(b.spin(), -rj * n);
    vtc = dot(uj - ui, t);
  };
  double vn_before, vt_before;
  measure(vn_before, vt_before);
  long steps = 0, contact_steps = 0;
  bool touched = false;
  const long max_steps = static_cast<long>(1000.0 * (ri + rj) / (vn0 * s.run.dt)) + 200000;
  while (steps < max_steps) {
    sim.step(false);
    ++steps;
    const Body& a = find(0);
    const Body& b = find(1);
    const double gap = std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y)) - ri - rj;
    if (gap < 0) {
      touched = true;
      ++contact_steps;
    } else if (touched) {
      break;
    }
  }
  double vn_after, vt_after;
  measure(vn_after, vt_after);
  return {-vn_after / vn_before, vt_before != 0 ? -vt_after / vt_before : 0.0, contact_steps};
}

}  // namespace grains
