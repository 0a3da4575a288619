// The fast paths against the portable ones: the AVX-512 pair loop against the scalar loop over
// hookean_contact() (forces, torques, springs, stress, overlap diagnosis) on dense sheared
// states with Lees-Edwards crossings, sliding and sticking contacts, mu_p = 0 and large mu_p,
// at one and two threads; the fused kick + drift against kick then drift, and the AVX-512
// integrator against the portable one; the neighbour list
// of an elongated box (cells ordered along its long axis) against brute force.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

#include "forces/contact_forces.hpp"
#include "core/random.hpp"
#include "integrate/velocity_verlet.hpp"
#include "io/binary_io.hpp"
#include "neighbor/neighbor_list.hpp"
#include "simulation.hpp"
#include "support/simd_runs.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {

struct State {
  ParticleState p;
  LeesEdwardsBox box;
  NeighborList list;
};

// A dense packing sheared for a while (the Lees-Edwards offset is well away from zero), then
// stirred: random spins and velocities and random springs, so that the contacts are a mix of
// sticking and sliding ones whatever mu_p.
State sheared_state(int n, double phi, double friction, std::uint64_t seed) {
  Scene s = packed_scene(n, phi, 2e-2, seed, friction);
  Simulation sim(s);
  sim.prepare();
  for (int k = 0; k < 600; ++k) sim.step(false);
  State st{sim.particles(), sim.box(), sim.neighbors()};
  Random rng(seed + 99);
  for (Body& b : st.p.body) {
    b.vx += 0.02 * (2 * rng.uniform() - 1);
    b.vy += 0.02 * (2 * rng.uniform() - 1);
    b.vz += 0.02 * (2 * rng.uniform() - 1);
    b.wx = 0.02 * (2 * rng.uniform() - 1);
    b.wy = 0.02 * (2 * rng.uniform() - 1);
    b.wz = 0.02 * (2 * rng.uniform() - 1);
  }
  for (Vec3& h : st.list.history) {
    const double scale = rng.uniform() < 0.5 ? 1e-3 : 0.2;  // small springs stick, large ones slide
    h = Vec3{scale * (2 * rng.uniform() - 1), scale * (2 * rng.uniform() - 1), scale * (2 * rng.uniform() - 1)};
  }
  return st;
}

// How the listed pairs of a state split: in contact, sliding, across the Lees-Edwards boundary.
struct Coverage {
  int contacts = 0, sliding = 0, sticking = 0, across = 0;
};
Coverage coverage(const State& st, const HookeanContact& law, double dt) {
  Coverage c;
  for (std::size_t k = 0; k < st.list.size(); ++k) {
    const Body& a = st.p.body[st.list.pair_i[k]];
    const Body& b = st.p.body[st.list.pair_j[k]];
    double dvx;
    const Vec3 d = st.box.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    Vec3 v{a.vx - b.vx + dvx, a.vy - b.vy, a.vz - b.vz};
    Vec3 xi = st.list.history[k];
    ContactForce f;
    if (!hookean_contact(law, dt, d, dot(d, d), v, a.spin(), b.spin(), a.radius, b.radius, a.mass, b.mass, xi, f))
      continue;
    ++c.contacts;
    if (std::fabs(a.y - b.y) > 0.5 * st.box.ly) ++c.across;
    const Vec3 n = d * (1.0 / norm(d));
    const Vec3 ft = f.force - dot(f.force, n) * n;
    const double fn = std::fabs(dot(f.force, n));
    if (norm(ft) >= law.friction * fn * (1 - 1e-12)) ++c.sliding;
    else ++c.sticking;
  }
  return c;
}

// |a - b| within a few ulps of the largest value of the field.
void expect_close(const std::vector<Vec3>& a, const std::vector<Vec3>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size());
  double scale = 0;
  for (const Vec3& v : a) scale = std::max({scale, std::fabs(v.x), std::fabs(v.y), std::fabs(v.z)});
  const double tol = 1e-14 * std::max(scale, 1e-300);
  int bad = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!(std::fabs(a[k].x - b[k].x) <= tol && std::fabs(a[k].y - b[k].y) <= tol && std::fabs(a[k].z - b[k].z) <= tol))
      ++bad;
  EXPECT_EQ(bad, 0) << what << ": " << bad << " of " << a.size() << " differ beyond " << tol;
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}

// Scalar and AVX-512 loops on copies of one state, three force evaluations in a row (the
// springs evolve), with the stress on the last.
void compare_paths(const State& base, const HookeanContact& law, int threads) {
  const double dt = 0.01;
  State s = base, v = base;
  ContactForces scalar, vector;
  scalar.set_kernel(PairKernel::Scalar);
  vector.set_kernel(PairKernel::Avx512);
  ContactStepStats ss, vs;
  for (int rep = 0; rep < 3; ++rep) {
    scalar.compute(s.p, s.box, s.list, law, dt, threads, rep == 2, ss);
    vector.compute(v.p, v.box, v.list, law, dt, threads, rep == 2, vs);
  }
  expect_close(s.p.force, v.p.force, "forces");
  expect_close(s.p.torque, v.p.torque, "torques");
  expect_close(s.list.history, v.list.history, "springs");
  // By construction (the same operations in the same order, no FMA) they are in fact identical.
  EXPECT_TRUE(same_bits(s.p.force, v.p.force) && same_bits(s.p.torque, v.p.torque) &&
              same_bits(s.list.history, v.list.history))
      << "the paths agree to round-off but no longer bit for bit";
  double vscale = 0;
  for (double c : ss.virial) vscale = std::max(vscale, std::fabs(c));
  ASSERT_GT(vscale, 0);
  for (int c = 0; c < 9; ++c) EXPECT_NEAR(ss.virial[c], vs.virial[c], 1e-14 * vscale) << "virial " << c;
  EXPECT_EQ(ss.contacts, vs.contacts);
  EXPECT_EQ(ss.max_overlap_ratio, vs.max_overlap_ratio);
  EXPECT_EQ(ss.worst_overlap, vs.worst_overlap);
  EXPECT_EQ(ss.worst_i, vs.worst_i);
  EXPECT_EQ(ss.worst_j, vs.worst_j);
  EXPECT_GT(ss.contacts, 0);
}

#define REQUIRE_AVX512()                                                                      \
  if (!ContactForces::avx512_supported()) GTEST_SKIP() << "this CPU has no AVX-512 F/DQ/VL: " \
                                                          "only the scalar pair loop can run here"

}  // namespace

TEST(PairLoopPaths, ScalarPathRunsAndIsAvailableEverywhere) {
  // The portable loop is always there; the default is AVX-512 exactly when the CPU has it.
  ContactForces f;
  EXPECT_NO_THROW(f.set_kernel(PairKernel::Scalar));
  EXPECT_EQ(f.kernel(), PairKernel::Scalar);
  if (!ContactForces::avx512_supported()) {
    EXPECT_THROW(f.set_kernel(PairKernel::Avx512), InputError);
    EXPECT_EQ(ContactForces::default_kernel(), PairKernel::Scalar);
  }
  const State st = sheared_state(300, 0.6, 0.5, 5);
  State a = st;
  ContactStepStats stats;
  f.compute(a.p, a.box, a.list, HookeanContact::make(1, 0.5, 0.5), 0.01, 1, true, stats);
  EXPECT_GT(stats.contacts, 100);
}

class PairLoopAgreement : public ::testing::TestWithParam<double> {};

TEST_P(PairLoopAgreement, VectorAndScalarAgreeOnDenseShearedStates) {
  REQUIRE_AVX512();
  const double mu = GetParam();
  const HookeanContact law = HookeanContact::make(1.0, mu, 0.5);
  for (std::uint64_t seed : {11u, 12u}) {
    const State st = sheared_state(600, 0.62, mu, seed);
    ASSERT_GT(st.box.offset, 0.5);  // the Lees-Edwards images are shifted
    const Coverage c = coverage(st, law, 0.01);
    EXPECT_GT(c.contacts, 500);
    EXPECT_GT(c.across, 10) << "contacts across the Lees-Edwards boundary";
    if (mu > 0 && mu < 5) {
      EXPECT_GT(c.sliding, 50);
      EXPECT_GT(c.sticking, 50);
    } else if (mu == 0) {
      EXPECT_EQ(c.sticking, 0);
    } else {
      EXPECT_GT(c.sticking, c.sliding);
    }
    for (int threads : {1, 2, 3}) {
      SCOPED_TRACE("mu " + std::to_string(mu) + ", seed " + std::to_string(seed) + ", threads " +
                   std::to_string(threads));
      compare_paths(st, law, threads);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Friction, PairLoopAgreement, ::testing::Values(0.0, 0.5, 10.0));

TEST(PairLoopPaths, OneAndTwoThreadsAgreeToRoundOff) {
  const State st = sheared_state(600, 0.6, 0.5, 21);
  const HookeanContact law = HookeanContact::make(1.0, 0.5, 0.5);
  for (PairKernel k : {PairKernel::Scalar, PairKernel::Avx512}) {
    if (k == PairKernel::Avx512 && !ContactForces::avx512_supported()) continue;
    State one = st, two = st;
    ContactForces f1, f2;
    f1.set_kernel(k);
    f2.set_kernel(k);
    ContactStepStats s1, s2;
    f1.compute(one.p, one.box, one.list, law, 0.01, 1, true, s1);
    f2.compute(two.p, two.box, two.list, law, 0.01, 2, true, s2);
    double scale = 0;
    for (const Vec3& f : one.p.force) scale = std::max(scale, norm(f));
    for (std::size_t i = 0; i < one.p.size(); ++i) {
      EXPECT_NEAR(one.p.force[i].x, two.p.force[i].x, 1e-13 * scale);
      EXPECT_NEAR(one.p.force[i].y, two.p.force[i].y, 1e-13 * scale);
      EXPECT_NEAR(one.p.force[i].z, two.p.force[i].z, 1e-13 * scale);
      EXPECT_NEAR(norm(one.p.torque[i] - two.p.torque[i]), 0.0, 1e-13 * scale);
    }
    EXPECT_TRUE(same_bits(one.list.history, two.list.history));  // per pair: no summation involved
    EXPECT_EQ(s1.contacts, s2.contacts);
    EXPECT_EQ(s1.max_overlap_ratio, s2.max_overlap_ratio);
    for (int c = 0; c < 9; ++c) EXPECT_NEAR(s1.virial[c], s2.virial[c], 1e-12 * std::fabs(s1.virial[4]));
  }
}

TEST(PairLoopPaths, WholeRunsAreTheSameOnBothPaths) {
  // `grains run` with GRAINS_SIMD=scalar and =avx512 steps the same trajectory: the fixed
  // normal stress controller feeds the stress back every step, so this covers the stress sum.
  REQUIRE_AVX512();
  const std::string dir = ::testing::TempDir() + "/grains_simd_paths";
  std::filesystem::remove_all(dir);
  const std::string json = R"({"particles": {"count": 300, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5],
                                            "seed": 3},
                              "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
                              "protocol": {"type": "fixed_normal_stress", "sigma_yy": 1e-3, "shear_rate": 1e-2,
                                           "controller": "paper", "gain": 2.0},
                              "run": {"dt": 0.01, "transient_strain": 0.05, "measure_strain": 0.1,
                                      "sample_every_strain": 0.01}})";
  auto run = [&](const std::string& scene, const std::string& simd) {
    return timeseries_with_simd_path(dir + (scene == json ? "/paper" : "/relative"), scene, simd);
  };
  const std::string scalar = run(json, "scalar"), vector = run(json, "avx512");
  EXPECT_GT(std::count(scalar.begin(), scalar.end(), '\n'), 10);
  EXPECT_EQ(scalar, vector);
  // The default (relative) controller, acting every few steps and kicking ahead in between.
  std::string relative = json;
  relative.replace(relative.find(R"("controller": "paper", "gain": 2.0)"), 34, R"("control_every_steps": 7)");
  const std::string scalar_r = run(relative, "scalar"), vector_r = run(relative, "avx512");
  EXPECT_GT(std::count(scalar_r.begin(), scalar_r.end(), '\n'), 10);
  EXPECT_EQ(scalar_r, vector_r);
  EXPECT_NE(scalar_r, scalar);
}

TEST(PairLoopPaths, OverlapDiagnosisIsTheSameOnBothPaths) {
  State st = sheared_state(300, 0.6, 0.5, 31);
  // Push one listed pair deep into each other: it must be the worst on both paths.
  std::size_t pick = st.list.size() / 2;
  const std::int32_t i = st.list.pair_i[pick], j = st.list.pair_j[pick];
  Body& a = st.p.body[i];
  const Body& b = st.p.body[j];
  double dvx;
  const Vec3 d = st.box.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
  const double target = 0.6 * (a.radius + b.radius);
  const Vec3 shift = d * (target / norm(d) - 1.0);
  a.x += shift.x;
  a.y += shift.y;
  a.z += shift.z;
  const HookeanContact law = HookeanContact::make(1.0, 0.5, 0.5);
  for (PairKernel k : {PairKernel::Scalar, PairKernel::Avx512}) {
    if (k == PairKernel::Avx512 && !ContactForces::avx512_supported()) continue;
    for (int threads : {1, 2}) {
      State c = st;
      ContactForces f;
      f.set_kernel(k);
      ContactStepStats stats;
      f.compute(c.p, c.box, c.list, law, 0.01, threads, false, stats);
      EXPECT_EQ(stats.worst_i, i) << ContactForces::kernel_name(k);
      EXPECT_EQ(stats.worst_j, j);
      EXPECT_NEAR(stats.worst_overlap, 0.4 * (a.radius + b.radius), 1e-9);
      EXPECT_NEAR(stats.max_overlap_ratio, stats.worst_overlap / std::min(a.radius, b.radius), 1e-12);
      // A position that is not a number is reported as a NaN overlap on that pair.
      c = st;
      c.p.body[i].x = std::numeric_limits<double>::quiet_NaN();
      f.compute(c.p, c.box, c.list, law, 0.01, threads, false, stats);
      EXPECT_TRUE(std::isnan(stats.max_overlap_ratio)) << ContactForces::kernel_name(k);
      EXPECT_TRUE(stats.worst_i == i || stats.worst_j == i);
    }
  }
}

TEST(Integration, FusedKickDriftIsKickThenDriftBitForBit) {
  State st = sheared_state(300, 0.6, 0.5, 41);
  ContactForces f;
  ContactStepStats stats;
  f.compute(st.p, st.box, st.list, HookeanContact::make(1, 0.5, 0.5), 0.01, 1, false, stats);
  st.box.advance(0.01);
  for (int threads : {1, 2}) {
    ParticleState a = st.p, b = st.p;
    kick(a, 0.005, threads);
    const DriftResult ra = drift(a, st.box, 0.01, threads);
    const DriftResult rb = kick_drift(b, st.box, 0.005, 0.01, threads);
    EXPECT_EQ(std::memcmp(a.body.data(), b.body.data(), a.size() * sizeof(Body)), 0);
    EXPECT_TRUE(same_bits(a.displacement, b.displacement));
    EXPECT_EQ(ra.max_displacement, rb.max_displacement);
    EXPECT_EQ(ra.finite, rb.finite);
  }
  // With the contact loop's thread ranges (the engine's partition with several threads) the
  // same bits as with equal ranges and as with one thread.
  for (int threads : {2, 3}) {
    ContactForces g;
    State c = st;
    g.compute(c.p, c.box, c.list, HookeanContact::make(1, 0.5, 0.5), 0.01, threads, false, stats);
    const std::int32_t* rows = g.thread_rows(c.p.size(), threads);
    ASSERT_NE(rows, nullptr);
    EXPECT_EQ(rows[0], 0);
    EXPECT_EQ(rows[threads], static_cast<std::int32_t>(c.p.size()));
    EXPECT_NE(rows[1], static_cast<std::int32_t>(c.p.size() / threads));  // unequal: pair counts, not particles
    ParticleState a = st.p, b = st.p, one = st.p;
    const DriftResult ra = kick_drift(a, st.box, 0.005, 0.01, threads, default_simd_path(), rows);
    const DriftResult rb = kick_drift(b, st.box, 0.005, 0.01, threads);
    const DriftResult r1 = kick_drift(one, st.box, 0.005, 0.01, 1);
    EXPECT_EQ(std::memcmp(a.body.data(), b.body.data(), a.size() * sizeof(Body)), 0);
    EXPECT_EQ(std::memcmp(a.body.data(), one.body.data(), a.size() * sizeof(Body)), 0);
    EXPECT_TRUE(same_bits(a.displacement, one.displacement));
    EXPECT_EQ(ra.max_displacement, rb.max_displacement);
    EXPECT_EQ(ra.max_displacement, r1.max_displacement);
    for (SimdPath path : {SimdPath::Scalar, default_simd_path()}) {
      ParticleState k = st.p, k1 = st.p;
      kick(k, 0.005, threads, path, rows);
      kick(k1, 0.005, 1, path);
      EXPECT_EQ(std::memcmp(k.body.data(), k1.body.data(), k.size() * sizeof(Body)), 0);
      const DriftResult d = drift(k, st.box, 0.01, threads, path, rows), d1 = drift(k1, st.box, 0.01, 1, path);
      EXPECT_EQ(std::memcmp(k.body.data(), k1.body.data(), k.size() * sizeof(Body)), 0);
      EXPECT_EQ(d.max_displacement, d1.max_displacement);
    }
  }
}

TEST(Integration, Avx512AndScalarLoopsAreTheSameBitForBit) {
  // The AVX-512 kick, drift and kick + drift against the portable loops, on a sheared state with
  // contact forces, particles pushed across every face (Lees-Edwards wrap) and, last, one that
  // is no longer finite.
  REQUIRE_AVX512();
  State st = sheared_state(300, 0.6, 0.5, 43);
  ContactForces f;
  ContactStepStats stats;
  f.compute(st.p, st.box, st.list, HookeanContact::make(1, 0.5, 0.5), 0.01, 1, false, stats);
  st.box.advance(0.01);
  Random rng(7);
  for (Body& b : st.p.body) {
    b.wx = 0.01 * (2 * rng.uniform() - 1);
    b.wy = 0.01 * (2 * rng.uniform() - 1);
    b.wz = 0.01 * (2 * rng.uniform() - 1);
  }
  for (Vec3& d : st.p.displacement) d = Vec3{0.1 * rng.uniform(), -0.1 * rng.uniform(), 0.05 * rng.uniform()};
  // A few particles next to each face, moving out of the box through it within one step.
  for (int k = 0; k < 12; ++k) {
    Body& b = st.p.body[17 * k + 3];
    const bool up = k % 2 == 0;
    double& x = k / 2 % 3 == 0 ? b.x : k / 2 % 3 == 1 ? b.y : b.z;
    double& v = k / 2 % 3 == 0 ? b.vx : k / 2 % 3 == 1 ? b.vy : b.vz;
    const double l = k / 2 % 3 == 0 ? st.box.lx : k / 2 % 3 == 1 ? st.box.ly : st.box.lz;
    x = up ? l - 1e-3 : 1e-3;
    v = up ? 1.0 : -1.0;
  }
  const auto same = [](const ParticleState& a, const ParticleState& b) {
    return std::memcmp(a.body.data(), b.body.data(), a.size() * sizeof(Body)) == 0 && same_bits(a.displacement, b.displacement);
  };
  for (int threads : {1, 2, 3}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    ParticleState a = st.p, b = st.p;
    kick(a, 0.005, threads, SimdPath::Scalar);
    kick(b, 0.005, threads, SimdPath::Avx512);
    EXPECT_TRUE(same(a, b)) << "kick";
    DriftResult ra = drift(a, st.box, 0.01, threads, SimdPath::Scalar);
    DriftResult rb = drift(b, st.box, 0.01, threads, SimdPath::Avx512);
    EXPECT_TRUE(same(a, b)) << "drift";
    EXPECT_EQ(ra.max_displacement, rb.max_displacement);
    EXPECT_TRUE(ra.finite && rb.finite);
    ra = kick_drift(a, st.box, 0.005, 0.01, threads, SimdPath::Scalar);
    rb = kick_drift(b, st.box, 0.005, 0.01, threads, SimdPath::Avx512);
    EXPECT_TRUE(same(a, b)) << "kick + drift";
    EXPECT_EQ(ra.max_displacement, rb.max_displacement);
    EXPECT_GT(ra.max_displacement, 0.1);
    for (const Body& q : b.body) {
      EXPECT_TRUE(q.x >= 0 && q.x < st.box.lx && q.y >= 0 && q.y < st.box.ly && q.z >= 0 && q.z < st.box.lz);
    }
    a.body[5].vy = b.body[5].vy = std::numeric_limits<double>::infinity();
    ra = kick_drift(a, st.box, 0.005, 0.01, threads, SimdPath::Scalar);
    rb = kick_drift(b, st.box, 0.005, 0.01, threads, SimdPath::Avx512);
    EXPECT_FALSE(ra.finite);
    EXPECT_FALSE(rb.finite);
    EXPECT_EQ(ra.max_displacement, rb.max_displacement);
  }
}

namespace {
// Steps that are not sampled apply the next step's first half kick in the force pass; the
// trajectory, the samples and a restart must be those without it.
void check_kick_ahead_is_bit_for_bit(const Scene& s) {
  Simulation a(s), b(s);  // a: observed only when sampled; b: after every step
  a.prepare();
  b.prepare();
  for (int k = 0; k < 3000; ++k) {
    const bool sample = k % 97 == 0;
    a.step(sample, sample);
    b.step(sample);
    if (sample) {
      ASSERT_EQ(std::memcmp(a.particles().body.data(), b.particles().body.data(), a.particles().size() * sizeof(Body)), 0)
          << "step " << k;
      EXPECT_EQ(a.sample().kinetic.xy(), b.sample().kinetic.xy());
      EXPECT_EQ(a.sample().pair().xy(), b.sample().pair().xy());
    }
  }
  // After an unsampled step the velocities differ by the half kick applied ahead ...
  a.step(false, false);
  b.step(false);
  EXPECT_NE(std::memcmp(a.particles().body.data(), b.particles().body.data(), a.particles().size() * sizeof(Body)), 0);
  // ... and the next sampled step brings them together again.
  a.step(true, true);
  b.step(true);
  EXPECT_EQ(std::memcmp(a.particles().body.data(), b.particles().body.data(), a.particles().size() * sizeof(Body)), 0);
  // A restart from a state saved with the half kick applied ahead continues to the same bits.
  a.step(false, false);
  b.step(false);
  BinaryWriter w;
  a.save_state(w);
  Simulation c(s);
  BinaryReader r(w.bytes().data(), w.bytes().size());
  c.load_state(r);
  for (int k = 0; k < 200; ++k) {
    c.step(k == 199, k == 199);
    b.step(k == 199);
  }
  EXPECT_EQ(std::memcmp(c.particles().body.data(), b.particles().body.data(), b.particles().size() * sizeof(Body)), 0);
}
}  // namespace

TEST(Integration, KickAheadGivesTheSameTrajectoryBitForBit) {
  // Dry fixed-volume steps.
  check_kick_ahead_is_bit_for_bit(packed_scene(300, 0.6, 1e-2, 9));
}

TEST(Integration, KickAheadGivesTheSameTrajectoryBitForBitBetweenControllerActions) {
  // Fixed normal stress with the relative controller: it acts every 10th step here (1e-3 strain);
  // the steps between take the stress-free, kick-ahead path, the acting ones the full one.
  const Scene s = normal_stress_scene(300, 1e-3, 1e-2, 0.58, 9);
  ASSERT_EQ(s.protocol.get<FixedNormalStressSpec>().controller, "relative");
  check_kick_ahead_is_bit_for_bit(s);
  Simulation sim(s);
  sim.prepare();
  const double ly0 = sim.box().ly;
  for (int k = 0; k < 9; ++k) sim.step(false, false);
  EXPECT_EQ(sim.box().ly, ly0);  // no action yet
  sim.step(false, false);
  EXPECT_NE(sim.box().ly, ly0);  // the 10th step acted
}

TEST(Integration, KickAheadGivesTheSameTrajectoryBitForBitForAWetScene) {
  // The implicit solve once per step works on the kicked velocities whoever kicked them: the
  // write-out kicks wet scenes too, with and without the log-order terms.
  Scene s = packed_scene(300, 0.58, 1e-2, 9);
  Scene::Lubrication l;
  l.viscosity = 1.0;
  s.lubrication = l;
  check_kick_ahead_is_bit_for_bit(s);
  s.lubrication->log_terms = true;
  check_kick_ahead_is_bit_for_bit(s);
}

TEST(Integration, KickInTheContactLoopIsComputeThenKickBitForBit) {
  // Dry steps apply the second half kick in the contact loop's last pass.
  const State st = sheared_state(300, 0.6, 0.5, 47);
  const HookeanContact law = HookeanContact::make(1, 0.5, 0.5);
  for (PairKernel k : {PairKernel::Scalar, PairKernel::Avx512}) {
    if (k == PairKernel::Avx512 && !ContactForces::avx512_supported()) continue;
    for (int threads : {1, 2}) {
      SCOPED_TRACE(std::string(ContactForces::kernel_name(k)) + ", threads " + std::to_string(threads));
      State a = st, b = st;
      ContactForces fa, fb;
      fa.set_kernel(k);
      fb.set_kernel(k);
      ContactStepStats sa, sb;
      fa.compute(a.p, a.box, a.list, law, 0.01, threads, true, sa);
      kick(a.p, 0.005, threads, k);
      fb.compute(b.p, b.box, b.list, law, 0.01, threads, true, sb, HalfKicks{0.005, 1});
      EXPECT_EQ(std::memcmp(a.p.body.data(), b.p.body.data(), a.p.size() * sizeof(Body)), 0);
      EXPECT_TRUE(same_bits(a.p.force, b.p.force) && same_bits(a.p.torque, b.p.torque));
      EXPECT_EQ(std::memcmp(sa.virial.data(), sb.virial.data(), sizeof(sa.virial)), 0);
    }
  }
}

TEST(NeighborListOrder, ElongatedBoxesMatchBruteForce) {
  // Cells are numbered along the long axis of an elongated box (and the contact loop's
  // threads cut there); the list must not change.
  Random rng(23);
  for (int trial = 0; trial < 12; ++trial) {
    ParticleState p;
    LeesEdwardsBox box;
    random_gas(p, box, 600, 0.2, rng.bits(), 0.0);
    // Stretch one axis by 6 and squeeze the other two: same volume, positions scaled.
    const int axis = trial % 3;
    const double s = 6.0, q = 1.0 / std::sqrt(s);
    double f[3] = {q, q, q};
    f[axis] = s;
    box.lx *= f[0];
    box.ly *= f[1];
    box.lz *= f[2];
    for (Body& b : p.body) {
      b.x *= f[0];
      b.y *= f[1];
      b.z *= f[2];
    }
    box.offset = rng.uniform(0, box.lx);
    box.shear_rate = 0.01;
    for (int threads : {1, 2}) {
      ParticleState c = p;
      NeighborList list;
      list.skin = 0.3;
      list.build(c, box, threads);
      EXPECT_EQ(list.id_pairs(c), NeighborList::brute_force_pairs(c, box, list.skin)) << "trial " << trial;
    }
  }
}
