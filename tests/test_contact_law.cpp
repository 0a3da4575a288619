// The dry contact law against analytic results (MODEL.md §10): binary restitution, the
// Coulomb cap, the tangential oscillation frequency, energy conservation without damping.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include "contact/hookean_contact.hpp"
#include "observables/binary_collision.hpp"
#include "simulation.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {

// Two spheres approaching along x at relative normal speed vn0 with relative tangential
// (y) speed vt0, run to separation; restitution from the line of centres at separation.
CollisionResult collide(double ri, double rj, double vn0, double vt0, double friction, double dt,
                        double restitution = 0.5) {
  return binary_collision(basic_scene(friction, restitution, dt), ri, rj, vn0, vt0);
}

}  // namespace

class NormalRestitution : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(NormalRestitution, IsHalfWithinHalfPercent) {
  const auto [ri, rj] = GetParam();
  const CollisionResult r = collide(ri, rj, 0.1, 0.0, 0.5, 0.01);
  EXPECT_NEAR(r.e_n, 0.5, 0.5 * 0.005) << "radii " << ri << ", " << rj;
  // The contact lasts about pi / omega_d with omega_d from the pair's effective mass.
  const double m1 = 4.0 / 3.0 * std::numbers::pi * ri * ri * ri, m2 = 4.0 / 3.0 * std::numbers::pi * rj * rj * rj;
  const double meff = m1 * m2 / (m1 + m2);
  const double zeta = HookeanContact::damping_for_restitution(0.5) / 2;
  const double tc = std::numbers::pi / (std::sqrt(1.0 / meff) * std::sqrt(1 - zeta * zeta));
  EXPECT_NEAR(r.contact_steps * 0.01, tc, 0.02);
}

INSTANTIATE_TEST_SUITE_P(RadiusPairs, NormalRestitution,
                         ::testing::Values(std::pair{1.0, 1.0}, std::pair{1.0, 1.4}, std::pair{1.4, 1.4}));

namespace {
// Independent reference for an oblique sticking impact: the continuous two-body equations in
// polar form (separation d, angle theta of the line of centres, spins, tangential spring),
// integrated by RK4 with a tiny step. Returns e_t = -w_end / w_0 for the contact-point slip w.
double reference_tangential_restitution(double ri, double rj, double vn0, double vt0) {
  const HookeanContact c = HookeanContact::make(1.0, 0.5, 0.5);
  const double mi = 4.0 / 3.0 * std::numbers::pi * ri * ri * ri, mj = 4.0 / 3.0 * std::numbers::pi * rj * rj * rj;
  const double meff = mi * mj / (mi + mj), Ii = 0.4 * mi * ri * ri, Ij = 0.4 * mj * rj * rj;
  const double eta_n = c.normal_damping(meff), eta_t = c.tangential_damping * eta_n;
  using State = std::array<double, 6>;  // d, d', theta', wi, wj, xi (theta itself is not needed)
  auto rhs = [&](const State& y) {
    const double d = y[0], dd = y[1], th = y[2];
    const double delta = ri + rj - d;
    const double fn = c.kn * delta - eta_n * dd;
    const double w = d * th - (ri * y[3] + rj * y[4]);
    const double ft = -c.kt * y[5] - eta_t * w;
    return State{dd, d * th * th + fn / meff, (ft / meff - 2 * dd * th) / d, -ri * ft / Ii, -rj * ft / Ij, w};
  };
  State y{ri + rj, -vn0, vt0 / (ri + rj), 0, 0, 0};
  const double w0 = vt0, h = 1e-4;
  for (int k = 0; k < 10000000; ++k) {
    auto add = [](const State& a, const State& b, double s) {
      State o;
      for (int q = 0; q < 6; ++q) o[q] = a[q] + s * b[q];
      return o;
    };
    const State k1 = rhs(y), k2 = rhs(add(y, k1, h / 2)), k3 = rhs(add(y, k2, h / 2)), k4 = rhs(add(y, k3, h));
    State next;
    for (int q = 0; q < 6; ++q) next[q] = y[q] + h / 6 * (k1[q] + 2 * k2[q] + 2 * k3[q] + k4[q]);
    if (next[0] >= ri + rj && k > 10) {
      const double s = (ri + rj - y[0]) / (next[0] - y[0]);  // interpolate to the separation
      const State e = add(y, add(next, y, -1.0), s);
      return -(e[0] * e[2] - (ri * e[3] + rj * e[4])) / w0;
    }
    y = next;
  }
  return NAN;
}
}  // namespace

TEST(TangentialRestitution, StickingObliqueImpactIsHalfInTheSmallOverlapLimit) {
  // |F_t|/|F_n| stays (2/7) vt0/vn0 = 0.057 < mu_p: the contact sticks throughout. With
  // k_t/k = 2/7 = m_t/m_eff and eta_t/eta_n = 2/7 the tangential and normal oscillations are
  // twins, so e_t = e_n up to the finite-overlap correction (next test). At impact speed 0.005
  // the maximum overlap is below 1% of the radius.
  for (auto [ri, rj] : {std::pair{1.0, 1.0}, std::pair{1.0, 1.4}, std::pair{1.4, 1.4}}) {
    const CollisionResult r = collide(ri, rj, 0.005, 0.001, 0.5, 0.01);
    EXPECT_NEAR(r.e_t, 0.5, 0.005) << "radii " << ri << ", " << rj;
    EXPECT_NEAR(r.e_n, 0.5, 0.0025);
  }
}

TEST(TangentialRestitution, MatchesTheContinuousTwoBodyEquationsAtImpactSpeedPointOne) {
  // At impact speed 0.1 (overlap ~5% of the radius) the line of centres shortens and turns
  // during the contact; orbital angular momentum then feeds the slip and e_t ~ 0.545 for the
  // model of MODEL.md §3 (one lever arm r). The engine must agree with an independent
  // integration of the same equations; the deviation from 0.5 is linear in the impact speed.
  for (auto [ri, rj] : {std::pair{1.0, 1.0}, std::pair{1.0, 1.4}, std::pair{1.4, 1.4}}) {
    const double ref = reference_tangential_restitution(ri, rj, 0.1, 0.02);
    const CollisionResult r = collide(ri, rj, 0.1, 0.02, 0.5, 0.01);
    EXPECT_NEAR(r.e_t, ref, 0.005 * ref) << "radii " << ri << ", " << rj;
    EXPECT_GT(ref, 0.53);
    EXPECT_LT(ref, 0.56);
    const double ref_slow = reference_tangential_restitution(ri, rj, 0.01, 0.002);
    EXPECT_NEAR((ref - 0.5) / (ref_slow - 0.5), 10.0, 1.5);
  }
}

TEST(TangentialRestitution, SlidingImpactChangesSlipByMuTimesNormalImpulse) {
  // Undamped (e = 1, so the normal force never turns tensile) and sliding throughout
  // ((2/7) vt0/vn0 = 0.29 > mu_p = 0.05): the tangential impulse is mu_p times the normal
  // impulse 2 m_eff vn0, so the slip changes by 3.5 mu_p * 2 vn0.
  // Slow impact: the line of centres barely turns during the contact.
  const double vn0 = 0.002, vt0 = 0.002, mu = 0.05;
  const CollisionResult r = collide(1.0, 1.0, vn0, vt0, mu, 0.01, 1.0);
  EXPECT_NEAR(r.e_n, 1.0, 1e-3);
  const double expected = 1.0 - 3.5 * mu * 2.0 * vn0 / vt0;
  EXPECT_NEAR(-r.e_t, expected, 0.002);
}

TEST(CoulombCap, SlidingContactHasTangentialForceMuTimesNormal) {
  HookeanContact c = HookeanContact::make(1.0, 0.5, 0.5);
  const Vec3 d{1.9, 0, 0};  // overlap 0.1 for two unit spheres
  const double r2 = dot(d, d);
  Vec3 xi{};
  ContactForce f;
  const Vec3 v{0, 0.05, 0.0};  // steady sliding in y
  bool sliding_seen = false;
  for (int step = 0; step < 2000; ++step) {
    ASSERT_TRUE(hookean_contact(c, 0.01, d, r2, v, {}, {}, 1.0, 1.0, 4.18879, 4.18879, xi, f));
    const double fn = std::fabs(f.force.x);
    const double ft = std::hypot(f.force.y, f.force.z);
    EXPECT_LE(ft, 0.5 * fn * (1 + 1e-12));
    if (std::fabs(ft - 0.5 * fn) < 1e-12 * fn) sliding_seen = true;
    // The spring never stores more than the cap allows.
    EXPECT_LE(c.kt * norm(xi), 0.5 * fn + 1e-12);
  }
  EXPECT_TRUE(sliding_seen);
  // Force opposes the slip; torque on each sphere is -r n x F_t.
  EXPECT_LT(f.force.y, 0);
  EXPECT_NEAR(f.torque_i.z, -1.0 * (1.0 * f.force.y), 1e-14);  // n = +x: (n x F)_z = F_y
  EXPECT_NEAR(f.torque_j.z, f.torque_i.z, 1e-14);
}

TEST(CoulombCap, FrictionlessContactHasNoTangentialForce) {
  HookeanContact c = HookeanContact::make(1.0, 0.0, 0.5);
  Vec3 xi{};
  ContactForce f;
  const Vec3 d{1.95, 0.1, 0};
  ASSERT_TRUE(hookean_contact(c, 0.01, d, dot(d, d), {0.01, 0.03, -0.02}, {0, 0, 0.1}, {}, 1, 1, 1, 1, xi, f));
  const Vec3 n = d * (1.0 / norm(d));
  const Vec3 ft = f.force - dot(f.force, n) * n;
  EXPECT_LT(norm(ft), 1e-15);
  EXPECT_LT(norm(f.torque_i), 1e-15);
}

TEST(TangentialSpring, StickingContactOscillatesAtTangentialFrequency) {
  // Sphere i against a fixed, very heavy sphere j, normal geometry held fixed; undamped.
  // Translation and rotation share the slip: 1/m_t = 1/m + r^2/I = 3.5/m, so
  // omega_t = sqrt(k_t / m_t) = sqrt(k/m) for k_t = 2/7 k.
  HookeanContact c = HookeanContact::make(1.0, 10.0, 1.0);
  const double r = 1.0, m = 4.0 / 3.0 * std::numbers::pi, inertia = 0.4 * m * r * r;
  const double heavy = 1e15;
  const Vec3 d{1.9, 0, 0};
  const double dt = 0.005;
  Vec3 xi{}, vel{0, 0.01, 0}, spin{};
  double pos_y = 0;
  ContactForce f;
  std::vector<double> crossings;
  double prev_v = vel.y;
  hookean_contact(c, dt, d, dot(d, d), vel, spin, {}, r, r, m, heavy, xi, f);
  for (int k = 0; k < 20000; ++k) {
    vel += (0.5 * dt / m) * Vec3{0, f.force.y, f.force.z};
    spin += (0.5 * dt / inertia) * f.torque_i;
    pos_y += vel.y * dt;
    hookean_contact(c, dt, d, dot(d, d), vel, spin, {}, r, r, m, heavy, xi, f);
    vel += (0.5 * dt / m) * Vec3{0, f.force.y, f.force.z};
    spin += (0.5 * dt / inertia) * f.torque_i;
    const double vt = vel.y - r * spin.z;  // v_t,y = v_y - (r w x n)_y with n = +x
    if (prev_v > 0 && vt <= 0) crossings.push_back(k * dt);
    prev_v = vt;
  }
  ASSERT_GE(crossings.size(), 4u);
  const double period = (crossings.back() - crossings.front()) / (crossings.size() - 1);
  const double omega = std::sqrt(c.kt / (m / 3.5));
  EXPECT_NEAR(period, 2 * std::numbers::pi / omega, 1e-3 * period);
  EXPECT_NEAR(omega, std::sqrt(1.0 / m), 1e-12);
}

namespace {
double total_energy(Simulation& sim) {
  const ParticleState& p = sim.particles();
  double e = 0;
  for (const Body& b : p.body)
    e += 0.5 * b.mass * (b.vx * b.vx + b.vy * b.vy + b.vz * b.vz) +
         0.5 / b.inv_inertia * (b.wx * b.wx + b.wy * b.wy + b.wz * b.wz);
  const NeighborList& l = sim.neighbors();
  for (std::size_t k = 0; k < l.size(); ++k) {
    const Body& a = p.body[l.pair_i[k]];
    const Body& b = p.body[l.pair_j[k]];
    double dvx;
    const Vec3 d = sim.box().minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    const double delta = a.radius + b.radius - norm(d);
    if (delta > 0) e += 0.5 * sim.contact_law().kn * delta * delta;
  }
  return e;
}

// RMS relative energy error after an undamped frictionless binary collision. The Hookean
// force has a kink at first touch and at separation, so the error of one collision depends
// on where in a step those fall; averaging over the entry phase and over the contact time
// (through the radius of one sphere) leaves the clean dt^2 scaling.
double collision_energy_error(double dt) {
  double sum2 = 0;
  const int samples = 64;
  for (int k = 0; k < samples; ++k) {
    Scene s = basic_scene(0.0, 1.0, dt);
    Simulation sim(s);
    sim.box() = LeesEdwardsBox{40, 40, 40, 0, 0};
    const double gap = 0.1 * dt * (k + 0.5) / samples;          // entry phase
    const double r2 = 1.2 + 0.4 * std::fmod(0.618034 * k, 1.0);  // contact time
    add_particle(sim.particles(), 10, 20, 20, 1.0);
    add_particle(sim.particles(), 11 + r2 + gap, 20.3, 20, r2);
    sim.particles().body[0].vx = 0.05;
    sim.particles().body[1].vx = -0.05;
    sim.start_from_state();
    const double e0 = total_energy(sim);
    for (long q = 0; q < static_cast<long>(30 / dt); ++q) sim.step(false);
    const double err = (total_energy(sim) - e0) / e0;
    sum2 += err * err;
  }
  return std::sqrt(sum2 / samples);
}

// Largest relative energy excursion of an undamped frictionless gas over 40 time units.
double gas_energy_error(double dt) {
  Scene s = basic_scene(0.0, 1.0, dt);
  Simulation sim(s);
  random_gas(sim.particles(), sim.box(), 200, 0.25, 11, 0.05);
  sim.start_from_state();
  const double e0 = total_energy(sim);
  double worst = 0;
  const long steps = static_cast<long>(std::llround(40.0 / dt));
  for (long k = 0; k < steps; ++k) {
    sim.step(false);
    worst = std::max(worst, std::fabs(total_energy(sim) - e0) / e0);
  }
  return worst;
}
}  // namespace

TEST(EnergyConservation, UndampedFrictionlessCollisionConvergesSecondOrder) {
  const double e1 = collision_energy_error(0.04), e2 = collision_energy_error(0.02), e3 = collision_energy_error(0.01);
  EXPECT_LT(e3, 1e-4);
  EXPECT_NEAR(e1 / e2, 4.0, 1.0);
  EXPECT_NEAR(e2 / e3, 4.0, 1.0);
}

TEST(EnergyConservation, UndampedFrictionlessGasHasNoDrift) {
  // Many-body trajectories are chaotic, so only the size of the error is compared.
  const double coarse = gas_energy_error(0.02), fine = gas_energy_error(0.005);
  EXPECT_LT(fine, 1e-5);
  EXPECT_GT(coarse / fine, 8.0);  // 16 for exact second order
}
