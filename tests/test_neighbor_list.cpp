// Lees-Edwards boundaries and the Verlet list: minimum image, crossings, the list against
// brute force at arbitrary offsets (and in (i, j) order), rebuild safety under shear, history across rebuilds.
#include <algorithm>
#include <numeric>
#include <random>
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/random.hpp"
#include "integrate/velocity_verlet.hpp"
#include "neighbor/neighbor_list.hpp"
#include "simulation.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

TEST(LeesEdwards, ParticleCrossingTheBottomGainsTheVelocityJump) {
  LeesEdwardsBox box{10, 12, 10, 3.5, 0.02};
  ParticleState p;
  add_particle(p, 5.0, 0.001, 5.0, 1.0);
  p.body[0].vx = 0.3;
  p.body[0].vy = -0.2;
  drift(p, box, 0.01, 1);
  EXPECT_NEAR(p.body[0].y, 12 - 0.001, 1e-12);
  EXPECT_NEAR(p.body[0].vx, 0.3 + 0.02 * 12, 1e-15);
  EXPECT_NEAR(p.body[0].x, 5.0 + 0.003 + 3.5, 1e-12);
  // and back up through the top: loses it again
  p.body[0].vy = 0.2;
  drift(p, box, 0.01, 1);
  EXPECT_NEAR(p.body[0].vx, 0.3, 1e-15);
  EXPECT_NEAR(p.body[0].x, 5.003 + 0.0054, 1e-12);  // moved with the boosted v_x, then shifted back
}

TEST(LeesEdwards, MinimumImageAcrossTheShearedBoundaryIsTheNearestImage) {
  Random rng(5);
  for (int trial = 0; trial < 2000; ++trial) {
    LeesEdwardsBox box{rng.uniform(8, 20), rng.uniform(8, 20), rng.uniform(8, 20), 0, 0.1};
    box.offset = rng.uniform(0, box.lx);
    const Vec3 a{rng.uniform(0, box.lx), rng.uniform(0, box.ly), rng.uniform(0, box.lz)};
    const Vec3 b{rng.uniform(0, box.lx), rng.uniform(0, box.ly), rng.uniform(0, box.lz)};
    double dvx;
    const Vec3 d = box.minimum_image(a - b, dvx);
    // Enumerate images of b: (b.x + k*off + m*lx, b.y + k*ly, b.z + n*lz)
    double best = 1e300, best_dv = 0;
    for (int k = -1; k <= 1; ++k)
      for (int m = -2; m <= 2; ++m)
        for (int n = -1; n <= 1; ++n) {
          const Vec3 img{b.x + k * box.offset + m * box.lx, b.y + k * box.ly, b.z + n * box.lz};
          const Vec3 e = a - img;
          if (dot(e, e) < best) {
            best = dot(e, e);
            best_dv = -k * box.velocity_jump();
          }
        }
    // Nearest in y first (|dy| <= ly/2), then nearest in x and z for that y image.
    if (std::fabs(d.y) < 0.5 * box.ly - 1e-9 && dot(d, d) <= best + 1e-9) {
      EXPECT_NEAR(dot(d, d), best, 1e-9);
      EXPECT_NEAR(dvx, best_dv, 1e-12);
    }
    EXPECT_LE(std::fabs(d.x), 0.5 * box.lx + 1e-12);
    EXPECT_LE(std::fabs(d.y), 0.5 * box.ly + 1e-12);
    EXPECT_LE(std::fabs(d.z), 0.5 * box.lz + 1e-12);
  }
}

TEST(LeesEdwards, AffineStateStaysAffine) {
  // One particle per y layer, layers 3.2 apart (more than a contact), moving with the flow:
  // nothing ever touches, so after many wraps of the Lees-Edwards offset every particle
  // must still move with u = shear_rate * y and sit where the affine flow put it.
  const double gdot = 0.01;
  Scene s = basic_scene(0.5, 0.5, 0.01, gdot);
  Simulation sim(s);
  sim.box() = LeesEdwardsBox{20, 25.6, 20, 0, gdot};
  Random rng(4);
  std::vector<Vec3> start;
  for (int k = 0; k < 8; ++k) {
    add_particle(sim.particles(), rng.uniform(0, 20), 1.5 + 3.2 * k, rng.uniform(0, 20), k % 2 ? 1.4 : 1.0);
    sim.particles().body[k].vx = gdot * sim.particles().body[k].y;
    start.push_back(sim.particles().body[k].position());
  }
  sim.start_from_state();
  const long steps = 50000;  // offset wraps gdot*ly*t/lx = 6.4 times
  for (long k = 0; k < steps; ++k) sim.step(false);
  const double t = steps * 0.01;
  for (std::size_t k = 0; k < sim.particles().size(); ++k) {
    const Body& b = sim.particles().body[k];
    const Vec3 x0 = start[sim.particles().id[k]];
    EXPECT_NEAR(b.vx, gdot * b.y, 1e-14);
    EXPECT_EQ(b.vy, 0.0);
    EXPECT_NEAR(b.y, x0.y, 1e-12);
    const double expect_x = std::fmod(x0.x + gdot * x0.y * t, 20.0);
    EXPECT_NEAR(std::remainder(b.x - expect_x, 20.0), 0.0, 1e-9);
  }
  EXPECT_NEAR(sim.strain(), gdot * t, 1e-9);
  EXPECT_NEAR(sim.box().offset, std::fmod(gdot * 25.6 * t, 20.0), 1e-8);
}

class NeighborListVsBruteForce : public ::testing::TestWithParam<int> {};

TEST_P(NeighborListVsBruteForce, SamePairsAtRandomOffsets) {
  const int threads = GetParam();
  Random rng(17);
  for (int trial = 0; trial < 40; ++trial) {
    ParticleState p;
    LeesEdwardsBox box;
    // Boxes from 2 to ~6 cells per side, random Lees-Edwards offsets.
    const int n = 30 + static_cast<int>(rng.uniform(0, 400));
    random_gas(p, box, n, 0.05 + 0.2 * rng.uniform(), rng.bits(), 0.0);
    box.offset = rng.uniform(0, box.lx);
    box.shear_rate = 0.01;
    NeighborList list;
    list.skin = 0.1 + 0.5 * rng.uniform();
    list.sort_particles = trial % 2 == 0;
    list.build(p, box, threads);
    EXPECT_EQ(list.id_pairs(p), NeighborList::brute_force_pairs(p, box, list.skin)) << "trial " << trial;
    // In (i, j) order, j > i: the pair loops' summation order (and so their bits) depends on it.
    for (std::size_t k = 0; k < list.size(); ++k) {
      ASSERT_LT(list.pair_i[k], list.pair_j[k]) << "trial " << trial << ", pair " << k;
      if (k > 0) {
        ASSERT_TRUE(list.pair_i[k - 1] < list.pair_i[k] ||
                    (list.pair_i[k - 1] == list.pair_i[k] && list.pair_j[k - 1] < list.pair_j[k]))
            << "trial " << trial << ", pair " << k;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Threads, NeighborListVsBruteForce, ::testing::Values(1, 2));

namespace {
// Every pair in contact must be in the list at every step of a sheared dense run.
void check_no_missed_contacts(double phi, double shear_rate, double dt, int steps) {
  Scene s = packed_scene(300, phi, shear_rate);
  s.run.dt = dt;
  Simulation sim(s);
  sim.prepare();
  for (int k = 0; k < steps; ++k) {
    sim.step(false);
    if (k % 7 != 0) continue;
    const auto listed = sim.neighbors().id_pairs(sim.particles());
    const std::set<std::pair<int, int>> in_list(listed.begin(), listed.end());
    for (const auto& pr : NeighborList::brute_force_pairs(sim.particles(), sim.box(), 0.0))
      ASSERT_TRUE(in_list.count(pr)) << "contact " << pr.first << "-" << pr.second << " missed at step " << k;
  }
  EXPECT_GT(sim.neighbors().builds(), 2);
}
}  // namespace

TEST(NeighborList, NoContactIsMissedUnderSlowShear) { check_no_missed_contacts(0.6, 1e-3, 0.01, 1500); }
TEST(NeighborList, NoContactIsMissedUnderFastShear) { check_no_missed_contacts(0.45, 0.03, 0.01, 3000); }

TEST(NeighborList, HistorySurvivesRebuildsAndResorting) {
  Scene s = packed_scene(300, 0.6, 1e-2);
  Simulation sim(s);
  sim.prepare();
  for (int k = 0; k < 300; ++k) sim.step(false);
  auto springs = [&]() {
    std::map<std::pair<int, int>, Vec3> out;
    const NeighborList& l = sim.neighbors();
    for (std::size_t k = 0; k < l.size(); ++k) {
      const int a = sim.particles().id[l.pair_i[k]], b = sim.particles().id[l.pair_j[k]];
      const Vec3 h = l.history[k];
      if (h.x != 0 || h.y != 0 || h.z != 0) out[{std::min(a, b), std::max(a, b)}] = a < b ? h : -h;
    }
    return out;
  };
  const auto before = springs();
  ASSERT_GT(before.size(), 100u);
  // Scramble the particle order (a seeded shuffle), with the list's pair indices moved along,
  // so the list still names the same pairs; then rebuild in that scrambled order and again
  // sorted: the same pairs carry the same springs each time.
  ParticleState& p = sim.particles();
  NeighborList& list = sim.neighbors();
  std::vector<std::int32_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 rng(20261220);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::int32_t> new_index(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) new_index[order[k]] = static_cast<std::int32_t>(k);
  const std::vector<std::int32_t> ids_before = p.id;
  p.permute(order);
  for (std::size_t k = 0; k < order.size(); ++k) ASSERT_EQ(p.id[k], ids_before[order[k]]);
  for (std::size_t k = 0; k < list.size(); ++k) {
    list.pair_i[k] = new_index[list.pair_i[k]];
    list.pair_j[k] = new_index[list.pair_j[k]];
  }
  EXPECT_EQ(springs(), before);  // the remapped list, before any rebuild
  std::size_t moved = 0;
  for (std::size_t k = 0; k < order.size(); ++k) moved += order[k] != static_cast<std::int32_t>(k);
  EXPECT_GT(moved, order.size() * 9 / 10) << "the shuffle should move nearly every particle";
  list.sort_particles = false;
  list.build(p, sim.box(), 1);  // built in the scrambled order
  EXPECT_EQ(springs(), before);
  for (std::size_t k = 0; k < order.size(); ++k) ASSERT_EQ(p.id[k], ids_before[order[k]]) << "not resorted";
  list.sort_particles = true;
  list.build(p, sim.box(), 2);  // and sorted again
  EXPECT_EQ(springs(), before);
}

TEST(NeighborList, ForcesDoNotDependOnWhenTheListWasBuilt) {
  // Two copies of one state: one rebuilt before the force evaluation. Same forces per id.
  Scene s = packed_scene(300, 0.6, 1e-2);
  Simulation a(s), b(s);
  a.prepare();
  b.prepare();
  for (int k = 0; k < 100; ++k) {
    a.step(false);
    b.step(false);
  }
  b.neighbors().build(b.particles(), b.box(), 1);
  a.step(false);
  b.step(false);
  std::map<int, Vec3> fa, fb;
  for (std::size_t k = 0; k < a.particles().size(); ++k) fa[a.particles().id[k]] = a.particles().force[k];
  for (std::size_t k = 0; k < b.particles().size(); ++k) fb[b.particles().id[k]] = b.particles().force[k];
  for (const auto& [id, f] : fa) {
    const Vec3 g = fb[id];
    EXPECT_NEAR(f.x, g.x, 1e-12);
    EXPECT_NEAR(f.y, g.y, 1e-12);
    EXPECT_NEAR(f.z, g.z, 1e-12);
  }
}
