// Whole-engine invariants: momentum conservation, thread-count independence, the stress
// routine, the packing generator.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include "simulation.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {
// Momentum relative to the imposed flow, sum m (v - shear_rate*y e_x): conserved by pair
// forces and unchanged by Lees-Edwards crossings (which shift v_x and u_x alike).
Vec3 peculiar_momentum(const Simulation& sim) {
  Vec3 p{};
  for (const Body& b : sim.particles().body) p += b.mass * Vec3{b.vx - sim.box().shear_rate * b.y, b.vy, b.vz};
  return p;
}
}  // namespace

TEST(Conservation, MomentumIsConservedUnderShearWithFriction) {
  for (double mu : {0.0, 0.5, 10.0}) {
    Scene s = packed_scene(300, 0.58, 1e-2, 5, mu);
    Simulation sim(s);
    sim.prepare();
    double mass = 0;
    for (const Body& b : sim.particles().body) mass += b.mass;
    const Vec3 p0 = peculiar_momentum(sim);
    for (int k = 0; k < 3000; ++k) sim.step(false);
    const Vec3 p1 = peculiar_momentum(sim);
    // Scale: total mass times the shear velocity across a particle.
    const double scale = mass * 1e-2 * 2.0;
    EXPECT_NEAR(p1.x, p0.x, 1e-10 * scale) << "mu " << mu;
    EXPECT_NEAR(p1.y, p0.y, 1e-10 * scale);
    EXPECT_NEAR(p1.z, p0.z, 1e-10 * scale);
  }
}

TEST(Threads, OneAndTwoThreadsAgreeToRoundOff) {
  Scene s = packed_scene(400, 0.6, 1e-2);
  Simulation one(s), two(s);
  one.prepare();
  two.set_threads(2);
  two.prepare();
  for (int k = 0; k < 400; ++k) {
    one.step(k % 50 == 0);
    two.step(k % 50 == 0);
  }
  const Sample a = one.sample(), b = two.sample();
  for (int c = 0; c < 9; ++c) EXPECT_NEAR(a.contact.sigma[c], b.contact.sigma[c], 1e-9 * std::fabs(a.contact.yy()));
  EXPECT_EQ(a.z.contacts, b.z.contacts);
  std::map<int, Vec3> pa;
  for (std::size_t k = 0; k < one.particles().size(); ++k) pa[one.particles().id[k]] = one.particles().body[k].position();
  for (std::size_t k = 0; k < two.particles().size(); ++k) {
    const Vec3 x = two.particles().body[k].position(), y = pa[two.particles().id[k]];
    EXPECT_NEAR(x.x, y.x, 1e-9);
    EXPECT_NEAR(x.y, y.y, 1e-9);
    EXPECT_NEAR(x.z, y.z, 1e-9);
  }
}

TEST(Stress, PairStressOfAStaticOverlapIsTheVirial) {
  // Two spheres overlapping by 0.1 along y at rest: F = k delta, Sigma_yy = d F / V.
  Scene s = basic_scene(0.5, 0.5, 0.01, 0.0);
  Simulation sim(s);
  sim.box() = LeesEdwardsBox{20, 20, 20, 0, 0};
  add_particle(sim.particles(), 10, 10, 10, 1.0);
  add_particle(sim.particles(), 10, 11.9, 10, 1.0);
  sim.start_from_state();
  const Sample smp = sim.sample();
  EXPECT_NEAR(smp.contact.yy(), 1.9 * 0.1 / 8000.0, 1e-15);
  EXPECT_NEAR(smp.contact.xy(), 0.0, 1e-18);
  EXPECT_NEAR(smp.contact.xx(), 0.0, 1e-18);
  EXPECT_EQ(smp.z.contacts, 1);
  EXPECT_DOUBLE_EQ(smp.z.z, 1.0);
}

TEST(Stress, KineticStressOfAffineFlowIsZero) {
  Scene s = basic_scene(0.5, 0.5, 0.01, 0.01);
  Simulation sim(s);
  sim.box() = LeesEdwardsBox{20, 20, 20, 0, 0.01};
  add_particle(sim.particles(), 3, 3, 3, 1.0);
  add_particle(sim.particles(), 13, 15, 9, 1.4);
  for (Body& b : sim.particles().body) b.vx = 0.01 * b.y;
  sim.start_from_state();
  const Sample smp = sim.sample();
  for (double c : smp.kinetic.sigma) EXPECT_NEAR(c, 0.0, 1e-20);
  sim.particles().body[0].vy = 0.1;
  const Sample moving = sim.sample();
  const double m = 4.0 / 3.0 * std::numbers::pi;
  EXPECT_NEAR(moving.kinetic.yy(), m * 0.01 / 8000.0, 1e-15);  // -sigma_yy = m v^2 / V
}

TEST(Packing, ReachesTheTargetFractionReproduciblyFromASeed) {
  Scene s = packed_scene(500, 0.62, 1e-3, 9);
  Simulation a(s), b(s);
  a.prepare();
  b.prepare();
  const Sample sa = a.sample();
  EXPECT_NEAR(sa.phi, 0.62, 1e-12);
  int small = 0;
  for (std::size_t k = 0; k < a.particles().size(); ++k) {
    EXPECT_EQ(a.particles().body[k].x, b.particles().body[k].x);
    small += a.particles().body[k].radius < 1.2;
  }
  EXPECT_EQ(small, 250);
  // Velocities start from the affine profile.
  for (const Body& q : a.particles().body) EXPECT_NEAR(q.vx, 1e-3 * q.y, 1e-15);
  // A different seed gives a different packing.
  Scene s2 = s;
  s2.particles.seed = 10;
  Simulation c(s2);
  c.prepare();
  EXPECT_NE(c.particles().body[0].x, a.particles().body[0].x);
}

// The packing is grown with its own time step (t_c / 465), not the run's: a time-step study must
// start every run from the same state. (At eta = 1 a wet packing keeps its preparation's
// overlaps for longer than a run lasts, so a packing grown at the run's dt made dt = 0.02 look
// like a 48% error of the implicit lubrication scheme; docs/stability.md section 2.)
TEST(Packing, DoesNotDependOnTheRunsTimeStep) {
  Scene s = packed_scene(200, 0.58, 1e-2, 4);
  Simulation ref(s);
  ref.prepare();
  for (const double dt : {1e-4, 0.02, 0.04}) {
    Scene t = s;
    t.run.dt = dt;
    Simulation other(t);
    other.prepare();
    for (std::size_t k = 0; k < ref.particles().size(); ++k) {
      ASSERT_EQ(other.particles().body[k].x, ref.particles().body[k].x) << "dt " << dt << ", particle " << k;
      ASSERT_EQ(other.particles().body[k].y, ref.particles().body[k].y) << "dt " << dt << ", particle " << k;
      ASSERT_EQ(other.particles().body[k].z, ref.particles().body[k].z) << "dt " << dt << ", particle " << k;
    }
  }
}
