// The lubrication solver's hot loops (engine/lubrication/lubrication_kernels.hpp): the
// portable and the AVX-512 implementations give the same bits — the screening of the Verlet
// list (same pairs, same separations and shifts), the pair values, the CG update with the
// block-Jacobi preconditioner, and so whole implicit solves and whole wet runs. The screening
// also selects exactly the pairs of the rule h = |d| - r_i - r_j <= h_max, with the values the
// scheme had before it was vectorised (a copy of that loop below).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "forces/contact_forces.hpp"
#include "lubrication/lubrication_kernels.hpp"
#include "lubrication/squeeze_lubrication.hpp"
#include "simulation.hpp"
#include "support/simd_runs.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {

#define REQUIRE_AVX512() \
  if (!avx512_supported()) GTEST_SKIP() << "this CPU has no AVX-512 F/DQ/VL: only the scalar kernels can run here"

// A dense sheared wet state (the Lees-Edwards images shifted).
const Simulation& wet_state() {
  static Simulation* sim = [] {
    Scene s = packed_scene(400, 0.58, 0.01, 7);
    Scene::Lubrication l;
    l.viscosity = 1.0;
    s.lubrication = l;
    auto* m = new Simulation(s);
    m->prepare();
    for (int k = 0; k < 800; ++k) m->step(false);
    return m;
  }();
  return *sim;
}

struct Screened {
  std::vector<std::int32_t> i, j;
  std::vector<double> dx, dy, dz, dvx, ri, rj, nx, ny, nz, c, shift;
  std::size_t count = 0;
};

Screened screen(const lub::Kernels& k, const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                std::size_t begin, std::size_t end, const LubricationParams& lp) {
  Screened s;
  const std::size_t cap = end - begin + 1;
  for (auto* v : {&s.i, &s.j}) v->resize(cap);
  for (auto* v : {&s.dx, &s.dy, &s.dz, &s.dvx, &s.ri, &s.rj, &s.nx, &s.ny, &s.nz, &s.c, &s.shift}) v->resize(cap);
  lub::ScreenInput in{list.pair_i.data(), list.pair_j.data(), p.body.data(), begin, end,
                      box.lx, box.ly, box.lz, 0.5 * box.ly, box.offset, box.velocity_jump(), lp.h_max};
  lub::ScreenOutput out{s.i.data(), s.j.data(), s.dx.data(), s.dy.data(), s.dz.data(), s.dvx.data(),
                        s.ri.data(), s.rj.data(), 0};
  k.screen(in, out);
  s.count = out.count;
  k.values({s.dx.data(), s.dy.data(), s.dz.data(), s.dvx.data(), s.ri.data(), s.rj.data(), s.nx.data(), s.ny.data(),
            s.nz.data(), s.c.data(), s.shift.data(), s.count, 6.0 * std::numbers::pi * lp.viscosity, lp.h_min});
  return s;
}

// The collection loop as it was before the kernels (SqueezeLubrication::collect at 3e5952d).
struct ReferencePair {
  std::int32_t i, j;
  Vec3 n, d;
  double c, shift;
};
std::vector<ReferencePair> reference_collect(const SqueezeLubrication& lub, const ParticleState& p,
                                             const LeesEdwardsBox& box, const NeighborList& list) {
  std::vector<ReferencePair> pairs;
  const double jump = box.velocity_jump(), half_ly = 0.5 * box.ly, h_max = lub.params().h_max;
  constexpr double kMagic = 6755399441055744.0;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Body& a = p.body[list.pair_i[k]];
    const Body& b = p.body[list.pair_j[k]];
    Vec3 d{a.x - b.x, a.y - b.y, a.z - b.z};
    double dvx = 0;
    if (d.y > half_ly) {
      d.y -= box.ly;
      d.x -= box.offset;
      dvx = -jump;
    } else if (d.y < -half_ly) {
      d.y += box.ly;
      d.x += box.offset;
      dvx = jump;
    }
    d.x -= box.lx * ((d.x / box.lx + kMagic) - kMagic);
    d.z -= box.lz * ((d.z / box.lz + kMagic) - kMagic);
    const double reach = a.radius + b.radius + h_max;
    const double r2 = d.x * d.x + d.y * d.y + d.z * d.z;
    if (r2 > reach * reach * (1.0 + 1e-9)) continue;
    const double dist = std::sqrt(r2);
    const double h = dist - a.radius - b.radius;
    if (h > h_max) continue;
    const double inv = 1.0 / dist;
    const Vec3 n{d.x * inv, d.y * inv, d.z * inv};
    pairs.push_back({list.pair_i[k], list.pair_j[k], n, d, lub.coefficient(a.radius, b.radius, h), n.x * dvx});
  }
  return pairs;
}

void expect_same(const Screened& a, const Screened& b) {
  ASSERT_EQ(a.count, b.count);
  for (std::size_t k = 0; k < a.count; ++k) {
    SCOPED_TRACE("pair " + std::to_string(k));
    ASSERT_EQ(a.i[k], b.i[k]);
    ASSERT_EQ(a.j[k], b.j[k]);
    for (auto m : {&Screened::dx, &Screened::dy, &Screened::dz, &Screened::dvx, &Screened::ri, &Screened::rj,
                   &Screened::nx, &Screened::ny, &Screened::nz, &Screened::c, &Screened::shift})
      ASSERT_EQ((a.*m)[k], (b.*m)[k]);
  }
}

}  // namespace

TEST(LubricationKernels, ScreeningSelectsThePairsInRangeWithTheSameValuesAsBefore) {
  const Simulation& sim = wet_state();
  LubricationParams lp;
  const SqueezeLubrication lub(lp);
  const auto ref = reference_collect(lub, sim.particles(), sim.box(), sim.neighbors());
  ASSERT_GT(ref.size(), 500u);
  ASSERT_LT(ref.size(), sim.neighbors().size());  // the screen drops pairs
  long crossing = 0;
  for (const auto& e : ref) crossing += e.shift != 0;
  EXPECT_GT(crossing, 5) << "pairs across the sheared boundary";
  for (SimdPath path : {SimdPath::Scalar, SimdPath::Avx512}) {
    if (path == SimdPath::Avx512 && !avx512_supported()) continue;
    SCOPED_TRACE(simd_path_name(path));
    const Screened s = screen(lub::kernels(path), sim.particles(), sim.box(), sim.neighbors(), 0,
                              sim.neighbors().size(), lp);
    ASSERT_EQ(s.count, ref.size());
    for (std::size_t k = 0; k < s.count; ++k) {
      ASSERT_EQ(s.i[k], ref[k].i);
      ASSERT_EQ(s.j[k], ref[k].j);
      ASSERT_EQ(s.dx[k], ref[k].d.x);
      ASSERT_EQ(s.dy[k], ref[k].d.y);
      ASSERT_EQ(s.dz[k], ref[k].d.z);
      ASSERT_EQ(s.nx[k], ref[k].n.x);
      ASSERT_EQ(s.ny[k], ref[k].n.y);
      ASSERT_EQ(s.nz[k], ref[k].n.z);
      ASSERT_EQ(s.c[k], ref[k].c);
      ASSERT_EQ(s.shift[k], ref[k].shift);
    }
  }
}

TEST(LubricationKernels, VectorAndScalarScreeningAgreeOnAnyRange) {
  REQUIRE_AVX512();
  const Simulation& sim = wet_state();
  LubricationParams lp;
  const std::size_t np = sim.neighbors().size();
  // Ranges that start and end inside a vector of 8, and an empty one.
  for (auto [b, e] : {std::pair<std::size_t, std::size_t>{0, np}, {3, np - 5}, {11, 12}, {7, 7}, {np - 13, np}}) {
    SCOPED_TRACE("range " + std::to_string(b) + " .. " + std::to_string(e));
    expect_same(screen(lub::kernels(SimdPath::Scalar), sim.particles(), sim.box(), sim.neighbors(), b, e, lp),
                screen(lub::kernels(SimdPath::Avx512), sim.particles(), sim.box(), sim.neighbors(), b, e, lp));
  }
  // Scaled to g = sqrt(h c) n.
  const Screened s = screen(lub::kernels(SimdPath::Scalar), sim.particles(), sim.box(), sim.neighbors(), 0, np, lp);
  std::vector<double> g[2][3];
  for (int p = 0; p < 2; ++p) {
    for (auto& v : g[p]) v.assign(s.count, 0.0);
    lub::kernels(p ? SimdPath::Avx512 : SimdPath::Scalar)
        .scale(s.nx.data(), s.ny.data(), s.nz.data(), s.c.data(), 0.01, g[p][0].data(), g[p][1].data(), g[p][2].data(),
               s.count);
  }
  for (int c = 0; c < 3; ++c) EXPECT_EQ(g[0][c], g[1][c]);
  EXPECT_EQ(g[0][0][0], std::sqrt(0.01 * s.c[0]) * s.nx[0]);
}

TEST(LubricationKernels, ContactLoopListsTheSamePairsAsTheScreen) {
  // Wet scenes take the pairs in range from the contact loop's own screen: the same pairs and
  // values as lub::Kernels::screen, bit for bit, with and without the stress sum; and forces,
  // torques and springs are those of the loop without the listing.
  REQUIRE_AVX512();
  const Simulation& sim = wet_state();
  LubricationParams lp;
  const std::size_t np = sim.neighbors().size();
  const Screened ref = screen(lub::kernels(SimdPath::Avx512), sim.particles(), sim.box(), sim.neighbors(), 0, np, lp);
  long crossing = 0;
  for (std::size_t k = 0; k < ref.count; ++k) crossing += ref.dvx[k] != 0;
  ASSERT_GT(crossing, 5) << "pairs across the sheared boundary";
  for (const bool stress : {false, true}) {
    SCOPED_TRACE(stress ? "with the stress" : "without the stress");
    ParticleState p = sim.particles(), q = sim.particles();
    NeighborList list = sim.neighbors(), list2 = sim.neighbors();
    ContactForces cf, plain;
    cf.set_kernel(SimdPath::Avx512);
    plain.set_kernel(SimdPath::Avx512);
    const HookeanContact law = HookeanContact::make(1.0, 0.5, 0.5);
    Screened got;
    for (auto* v : {&got.i, &got.j}) v->resize(np + 1);
    for (auto* v : {&got.dx, &got.dy, &got.dz, &got.dvx, &got.ri, &got.rj, &got.nx, &got.ny, &got.nz, &got.c, &got.shift})
      v->resize(np + 1);
    lub::ScreenOutput out{got.i.data(), got.j.data(), got.dx.data(), got.dy.data(), got.dz.data(), got.dvx.data(),
                          got.ri.data(), got.rj.data(), 123};
    ContactStepStats st, st2;
    ASSERT_TRUE(cf.compute(p, sim.box(), list, law, 0.01, 1, stress, st, HalfKicks{}, &out, lp.h_max));
    EXPECT_FALSE(plain.compute(q, sim.box(), list2, law, 0.01, 1, stress, st2));
    got.count = out.count;
    lub::kernels(SimdPath::Avx512)
        .values({got.dx.data(), got.dy.data(), got.dz.data(), got.dvx.data(), got.ri.data(), got.rj.data(),
                 got.nx.data(), got.ny.data(), got.nz.data(), got.c.data(), got.shift.data(), got.count,
                 6.0 * std::numbers::pi * lp.viscosity, lp.h_min});
    expect_same(ref, got);
    for (std::size_t i = 0; i < p.size(); ++i) {
      ASSERT_EQ(p.force[i].x, q.force[i].x);
      ASSERT_EQ(p.torque[i].z, q.torque[i].z);
    }
    for (std::size_t k = 0; k < np; ++k) ASSERT_EQ(list.history[k].y, list2.history[k].y);
    EXPECT_EQ(st.virial, st2.virial);
    // Two threads: no listing (the ranges would list out of order); the caller screens itself.
    ParticleState r = sim.particles();
    NeighborList list3 = sim.neighbors();
    EXPECT_FALSE(cf.compute(r, sim.box(), list3, law, 0.01, 2, stress, st, HalfKicks{}, &out, lp.h_max));
  }
}

TEST(LubricationKernels, VectorAndScalarDiagonalProductAgree) {
  REQUIRE_AVX512();
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::size_t n = 4 * 24;
  std::vector<double> d(n), z(n), v(n);
  for (auto* a : {&d, &z, &v})
    for (std::size_t k = 0; k < n; ++k) (*a)[k] = k % 4 == 3 ? 0.0 : u(rng);  // (x, y, z, 0) per particle
  for (bool with_z : {true, false}) {
    std::vector<double> vs = v, vv = v, os(n), ov(n);
    const double as = lub::kernels(SimdPath::Scalar).diagonal(d.data(), with_z ? z.data() : nullptr, 0.61, vs.data(),
                                                               os.data(), n);
    const double av = lub::kernels(SimdPath::Avx512).diagonal(d.data(), with_z ? z.data() : nullptr, 0.61, vv.data(),
                                                               ov.data(), n);
    EXPECT_EQ(vs, vv);
    EXPECT_EQ(os, ov);
    EXPECT_EQ(as, av);
    EXPECT_EQ(vs[7], with_z ? z[7] + 0.61 * v[7] : v[7]);
    EXPECT_EQ(os[7], d[7] * vs[7]);
  }
}

TEST(LubricationKernels, VectorAndScalarPairProductAgree) {
  REQUIRE_AVX512();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::size_t n = 40;
  std::vector<lub::SolverPair> sp;
  for (std::int32_t i = 0; i < static_cast<std::int32_t>(n); ++i)
    for (std::int32_t j = i + 1; j < static_cast<std::int32_t>(n); j += 1 + static_cast<std::int32_t>(rng() % 9))
      sp.push_back({u(rng), u(rng), u(rng), i, j});
  std::vector<double> v(4 * n), base(4 * n);
  for (std::size_t k = 0; k < 4 * n; ++k) {
    v[k] = k % 4 == 3 ? 0.0 : u(rng);
    base[k] = k % 4 == 3 ? 0.0 : u(rng);
  }
  std::vector<double> os = base, ov = base;
  const double ws = lub::kernels(SimdPath::Scalar).pairs(sp.data(), sp.size(), v.data(), os.data());
  const double wv = lub::kernels(SimdPath::Avx512).pairs(sp.data(), sp.size(), v.data(), ov.data());
  EXPECT_EQ(ws, wv);
  EXPECT_EQ(os, ov);
  // And what it computes: out - base = R v, v . R v = the sum of w^2.
  double vrv = 0;
  for (std::size_t k = 0; k < 4 * n; ++k) vrv += v[k] * (os[k] - base[k]);
  EXPECT_NEAR(vrv, ws, 1e-12 * std::fabs(ws));
}

TEST(LubricationKernels, VectorAndScalarBlocksAndInversesAgree) {
  REQUIRE_AVX512();
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::size_t n = 32, np = 90;
  std::vector<double> gx(np), gy(np), gz(np);
  std::vector<std::int32_t> pi(np), pj(np);
  for (std::size_t k = 0; k < np; ++k) {
    gx[k] = u(rng), gy[k] = u(rng), gz[k] = u(rng);
    pi[k] = static_cast<std::int32_t>(rng() % (n - 1));
    pj[k] = pi[k] + 1 + static_cast<std::int32_t>(rng() % (n - 1 - pi[k]));
  }
  std::vector<double> blocks0(8 * n, 0.0);
  for (std::size_t i = 0; i < n; ++i) blocks0[8 * i] = blocks0[8 * i + 3] = blocks0[8 * i + 5] = 1.0 + 0.1 * i;
  std::vector<double> blocks[2], inv[2];
  std::vector<lub::SolverPair> sp[2];
  for (int p = 0; p < 2; ++p) {
    const lub::Kernels& k = lub::kernels(p ? SimdPath::Avx512 : SimdPath::Scalar);
    blocks[p] = blocks0;
    sp[p].resize(np);
    inv[p].assign(12 * n, -1.0);
    k.pair_blocks(gx.data(), gy.data(), gz.data(), pi.data(), pj.data(), np, sp[p].data(), blocks[p].data());
    k.block_inverse(blocks[p].data(), inv[p].data(), n);
  }
  EXPECT_EQ(blocks[0], blocks[1]);
  EXPECT_EQ(inv[0], inv[1]);
  for (std::size_t k = 0; k < np; ++k) {
    EXPECT_EQ(sp[0][k].gx, sp[1][k].gx);
    EXPECT_EQ(sp[0][k].j, sp[1][k].j);
  }
  // The inverse is one: B^-1 B = I for particle 5.
  const std::size_t i = 5;
  const double* d = &blocks[0][8 * i];
  const double b[3][3] = {{d[0], d[1], d[2]}, {d[1], d[3], d[4]}, {d[2], d[4], d[5]}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double e = 0;
      for (int m = 0; m < 3; ++m) e += inv[0][lub::block_entry(i, r, m)] * b[m][c];
      EXPECT_NEAR(e, r == c ? 1.0 : 0.0, 1e-12);
    }
  EXPECT_EQ(inv[0][lub::block_entry(i, 3, 1)], 0.0);
}

TEST(LubricationKernels, VectorAndScalarUpdateAgree) {
  REQUIRE_AVX512();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::size_t stride = 24;
  std::vector<double> s(4 * stride), q(4 * stride), x(4 * stride), r(4 * stride), inv(12 * stride);
  for (auto* v : {&s, &q, &x, &r})
    for (std::size_t k = 0; k < v->size(); ++k) (*v)[k] = k % 4 == 3 ? 0.0 : u(rng);  // (x, y, z, 0) per particle
  for (std::size_t k = 0; k < inv.size(); ++k) inv[k] = k % 4 == 3 ? 0.0 : u(rng);  // (row 3 of the blocks: 0)
  for (bool with_inv : {true, false}) {
    std::vector<double> xs = x, rs = r, zs(4 * stride), xv = x, rv = r, zv(4 * stride);
    double rr[2] = {0, 0}, rz[2] = {0, 0};
    lub::kernels(SimdPath::Scalar).update(0.37, s.data(), q.data(), xs.data(), rs.data(), with_inv ? inv.data() : nullptr,
                                          zs.data(), stride, &rr[0], &rz[0]);
    lub::kernels(SimdPath::Avx512).update(0.37, s.data(), q.data(), xv.data(), rv.data(), with_inv ? inv.data() : nullptr,
                                          zv.data(), stride, &rr[1], &rz[1]);
    EXPECT_EQ(xs, xv);
    EXPECT_EQ(rs, rv);
    EXPECT_EQ(zs, zv);
    EXPECT_EQ(rr[0], rr[1]);
    EXPECT_EQ(rz[0], rz[1]);
    // And what it computes: particle 3's z = B r with its block.
    if (with_inv) {
      const std::size_t i = 3;
      const double expect =
          inv[lub::block_entry(i, 1, 0)] * rs[4 * i] + inv[lub::block_entry(i, 1, 1)] * rs[4 * i + 1] +
          inv[lub::block_entry(i, 1, 2)] * rs[4 * i + 2];
      EXPECT_EQ(zs[4 * i + 1], expect);
      EXPECT_EQ(xs[5], x[5] + 0.37 * s[5]);
    }
  }
}

TEST(LubricationKernels, ImplicitSolvesAreTheSameOnBothPaths) {
  REQUIRE_AVX512();
  const Simulation& sim = wet_state();
  for (auto pc : {LubricationParams::Preconditioner::BlockJacobi, LubricationParams::Preconditioner::SymmetricGaussSeidel}) {
    LubricationParams lp;
    lp.preconditioner = pc;
    LubricationStepStats st[2];
    std::vector<Body> out[2];
    for (int k = 0; k < 2; ++k) {
      SqueezeLubrication lub(lp);
      lub.set_simd_path(k ? SimdPath::Avx512 : SimdPath::Scalar);
      ParticleState p = sim.particles();
      const double dt = sim.scene().run.dt;
      lub.implicit_update(p, sim.box(), sim.neighbors(), dt, true, st[k], dt);
      // A second solve from the first one's warm start.
      lub.invalidate_geometry();
      lub.implicit_update(p, sim.box(), sim.neighbors(), dt, true, st[k], dt);
      out[k] = p.body;
    }
    EXPECT_GT(st[0].iterations, 0);
    EXPECT_EQ(st[0].iterations, st[1].iterations);
    EXPECT_EQ(st[0].residual, st[1].residual);
    EXPECT_EQ(st[0].dissipation, st[1].dissipation);
    for (int c = 0; c < 9; ++c) EXPECT_EQ(st[0].virial[c], st[1].virial[c]);
    for (std::size_t i = 0; i < out[0].size(); ++i) {
      ASSERT_EQ(out[0][i].vx, out[1][i].vx);
      ASSERT_EQ(out[0][i].vy, out[1][i].vy);
      ASSERT_EQ(out[0][i].vz, out[1][i].vz);
    }
  }
}

TEST(LubricationKernels, WholeWetRunsAreTheSameOnBothPaths) {
  // A wet scene at fixed normal stress (the lubrication stress fed back every step).
  REQUIRE_AVX512();
  const std::string dir = ::testing::TempDir() + "/grains_lubrication_simd_paths";
  std::filesystem::remove_all(dir);
  const std::string json = R"({"particles": {"count": 300, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5],
                                            "seed": 3},
                              "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
                              "protocol": {"type": "fixed_normal_stress", "sigma_yy": 1e-2, "shear_rate": 1e-2,
                                           "controller": "paper", "gain": 0.5,
                                           "start_phi": 0.56},
                              "lubrication": {"viscosity": 1.0},
                              "run": {"dt": 0.01, "transient_strain": 0.03, "measure_strain": 0.05,
                                      "sample_every_strain": 0.005}})";
  auto run = [&](const std::string& simd) { return timeseries_with_simd_path(dir, json, simd); };
  const std::string scalar = run("scalar"), vector = run("avx512");
  EXPECT_GT(std::count(scalar.begin(), scalar.end(), '\n'), 10);
  EXPECT_EQ(scalar, vector);
}
