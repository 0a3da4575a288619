// Lubrication (MODEL.md §4): two spheres pushed together by a constant force follow the
// analytic squeeze law h(t) = h0 exp(-F t / kappa) (from F = kappa hdot / h, inertia
// negligible) down to h_min, with both the implicit and the explicit scheme; the implicit
// one at the dry time step, with one solve per half kick or one per step, either
// preconditioner. On a dense sheared state the implicit solve's tolerance bounds the error of
// the lubrication stress it returns, and both preconditioners reach the same solution. The
// lubrication stress of one pair has the sign of the squeeze: compressive when it closes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "lubrication/squeeze_lubrication.hpp"
#include "observables/stress.hpp"
#include "run/runner.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {
struct SqueezeRun {
  std::vector<double> t, h;
};

SqueezeRun squeeze(LubricationParams::Scheme scheme, double dt, double force, double eta,
                   LubricationParams::Split split = LubricationParams::Split::EachHalfKick,
                   LubricationParams::Preconditioner pc = LubricationParams::Preconditioner::BlockJacobi) {
  LubricationParams lp;
  lp.viscosity = eta;
  lp.scheme = scheme;
  lp.split = split;
  lp.preconditioner = pc;
  SqueezeLubrication lub(lp);
  ParticleState p;
  LeesEdwardsBox box{40, 40, 40, 0, 0};
  const double h0 = 0.04;
  add_particle(p, 10, 20, 20, 1.0);
  add_particle(p, 12 + h0, 20, 20, 1.0);
  NeighborList list;
  list.skin = 0.3;
  list.sort_particles = false;
  list.build(p, box, 1);
  LubricationStepStats stats;
  SqueezeRun out;
  double t = 0;
  while (true) {
    const double h = p.body[1].x - p.body[0].x - 2.0;
    out.t.push_back(t);
    out.h.push_back(h);
    if (h < 2e-3 || t > 1e4) break;
    auto kick = [&](double h) {
      for (int i = 0; i < 2; ++i) p.force[i] = Vec3{i == 0 ? force : -force, 0, 0};
      if (scheme == LubricationParams::Scheme::Explicit) lub.add_forces(p, box, list, false, stats);
      for (int i = 0; i < 2; ++i) p.body[i].vx += h * p.force[i].x * p.body[i].inv_mass;
    };
    const bool implicit = scheme == LubricationParams::Scheme::Implicit;
    if (implicit && split == LubricationParams::Split::OncePerStep) {
      // The engine's step: the previous step's half kick and this one's (both with the forces
      // at x_n), one lubrication solve over dt, drift.
      kick(dt);
      lub.implicit_update(p, box, list, dt, false, stats, dt);
      for (int i = 0; i < 2; ++i) p.body[i].x += dt * p.body[i].vx;
      lub.invalidate_geometry();
    } else {
      // Half kick, half lubrication, drift, half kick, half lubrication.
      auto half = [&]() {
        kick(0.5 * dt);
        if (implicit) lub.implicit_update(p, box, list, 0.5 * dt, false, stats, 0.5 * dt);
      };
      half();
      for (int i = 0; i < 2; ++i) p.body[i].x += dt * p.body[i].vx;
      lub.invalidate_geometry();
      half();
    }
    t += dt;
  }
  return out;
}

void expect_squeeze_law(const SqueezeRun& r, double force, double eta) {
  const double kappa = 6 * std::numbers::pi * eta * 0.25;
  ASSERT_GT(r.t.size(), 100u);
  // Compare after the (tiny) inertial start, m_eff h0 / kappa.
  for (std::size_t k = r.t.size() / 20; k < r.t.size(); k += r.t.size() / 20) {
    const double expected = 0.04 * std::exp(-force * r.t[k] / kappa);
    EXPECT_NEAR(r.h[k] / expected, 1.0, 0.01) << "t = " << r.t[k] << ", h = " << r.h[k];
  }
  EXPECT_LT(r.h.back(), 2e-3);
}
}  // namespace

TEST(Lubrication, ImplicitSqueezeFollowsTheAnalyticLawAtTheDryTimeStep) {
  // dt = 0.01 is far beyond the explicit limit near contact (2 m_eff h / kappa ~ 2e-3 at h = 2e-3).
  expect_squeeze_law(squeeze(LubricationParams::Scheme::Implicit, 0.01, 0.05, 1.0), 0.05, 1.0);
}

TEST(Lubrication, ImplicitOncePerStepSqueezeFollowsTheAnalyticLawAtTheDryTimeStep) {
  for (auto pc : {LubricationParams::Preconditioner::BlockJacobi, LubricationParams::Preconditioner::SymmetricGaussSeidel})
    expect_squeeze_law(squeeze(LubricationParams::Scheme::Implicit, 0.01, 0.05, 1.0,
                               LubricationParams::Split::OncePerStep, pc),
                       0.05, 1.0);
}

TEST(Lubrication, ExplicitSqueezeFollowsTheAnalyticLawBelowItsLimit) {
  expect_squeeze_law(squeeze(LubricationParams::Scheme::Explicit, 2e-4, 0.05, 1.0), 0.05, 1.0);
}

TEST(Lubrication, ExplicitSchemeBlowsUpAboveItsLimitImplicitDoesNot) {
  // The explicit limit for two unit spheres at h_min: 2 m_eff h_min / kappa.
  LubricationParams lp;
  lp.viscosity = 1.0;
  const double limit = SqueezeLubrication::explicit_time_step_limit(lp, 1.0, 1.0);
  EXPECT_NEAR(limit, 2 * (2.0 / 3.0 * std::numbers::pi) * 1e-3 / (6 * std::numbers::pi * 0.25), 1e-12);
  // Pressed to h_min, a relative velocity kick decays implicitly but grows explicitly at 3x the limit.
  for (auto scheme : {LubricationParams::Scheme::Implicit, LubricationParams::Scheme::Explicit}) {
    lp.scheme = scheme;
    SqueezeLubrication lub(lp);
    ParticleState p;
    LeesEdwardsBox box{40, 40, 40, 0, 0};
    add_particle(p, 10, 20, 20, 1.0);
    add_particle(p, 12.0005, 20, 20, 1.0);
    p.body[0].vx = 1e-3;
    NeighborList list;
    list.sort_particles = false;
    list.build(p, box, 1);
    LubricationStepStats stats;
    const double dt = 3 * limit;
    for (int k = 0; k < 50; ++k) {
      p.force[0] = p.force[1] = Vec3{};
      if (scheme == LubricationParams::Scheme::Explicit) {
        lub.add_forces(p, box, list, false, stats);
        for (int i = 0; i < 2; ++i) p.body[i].vx += dt * p.force[i].x * p.body[i].inv_mass;
      } else {
        lub.implicit_update(p, box, list, dt, false, stats);
      }
    }
    const double w = std::fabs(p.body[0].vx - p.body[1].vx);
    if (scheme == LubricationParams::Scheme::Implicit)
      EXPECT_LT(w, 1e-6);
    else
      EXPECT_GT(w, 1.0);  // grew by |1 - 3*2|^50
  }
}

TEST(Lubrication, StressIsCompressiveWhenAPairApproachesAndTensileWhenItSeparates) {
  // Two spheres stacked along y, gap 0.02, moving apart or together at relative speed w: the
  // squeeze force on each is kappa w / h along the line of centres, so the lubrication's
  // Sigma_yy = |d| kappa w_approach / (h V), positive (compressive, as a contact's) when the gap
  // closes and negative when it opens. Explicit scheme: exactly that. Implicit scheme (one solve
  // over dt): the same sign, and the value of the solved relative velocity.
  const double eta = 1.0, h0 = 0.02, w = 1e-3;
  const double kappa = 6 * std::numbers::pi * eta * 0.25;
  for (const double approach : {w, -w}) {
    for (const auto scheme : {LubricationParams::Scheme::Explicit, LubricationParams::Scheme::Implicit}) {
      LubricationParams lp;
      lp.viscosity = eta;
      lp.scheme = scheme;
      SqueezeLubrication lub(lp);
      ParticleState p;
      LeesEdwardsBox box{40, 40, 40, 0, 0};
      add_particle(p, 20, 10, 20, 1.0);
      add_particle(p, 20, 12 + h0, 20, 1.0);
      p.body[0].vy = 0.5 * approach;  // the lower sphere moves up when approach > 0
      p.body[1].vy = -0.5 * approach;
      NeighborList list;
      list.skin = 0.3;
      list.sort_particles = false;
      list.build(p, box, 1);
      LubricationStepStats stats;
      double expected_w = approach;
      if (scheme == LubricationParams::Scheme::Explicit) {
        lub.add_forces(p, box, list, true, stats);
      } else {
        lub.implicit_update(p, box, list, 0.01, true, stats);
        expected_w = p.body[0].vy - p.body[1].vy;  // the solved approach speed
        EXPECT_GT(expected_w * approach, 0.0);
        EXPECT_LT(std::fabs(expected_w), std::fabs(approach));  // damped, not reversed
      }
      const StressTensor s = pair_stress(stats.virial, box.volume());
      const double expected = (2 + h0) * kappa * expected_w / (h0 * box.volume());
      EXPECT_NEAR(s.yy() / expected, 1.0, 1e-9) << "approach " << approach;
      EXPECT_GT(s.yy() * approach, 0.0) << "approach " << approach;
      EXPECT_NEAR(s.xy(), 0.0, 1e-15);
    }
  }
}

TEST(Lubrication, ViscousScalingSigmaXyProportionalToViscousShearRate) {
  // phi = 0.55, St = gdot/eta << 1: in the viscous limit Sigma_xy / gdot_w is a constant, so a
  // decade of gdot_w (eta = 0.5 -> 5 at gdot_d = 0.01) must leave it unchanged. Same packing
  // and strain window for both, so the comparison is tighter than either error bar.
  std::vector<double> ratio;
  for (double eta : {0.5, 5.0}) {
    Scene s = packed_scene(200, 0.55, 0.01, 5);
    Scene::Lubrication l;
    l.viscosity = eta;
    s.lubrication = l;
    s.run.transient_strain = 0.05;
    s.run.measure_strain = 0.15;
    s.run.sample_every_strain = 0.005;
    const nlohmann::json out = Runner(s, RunOptions{"", 1, false, 0, ""}).run();
    ASSERT_EQ(out["outcome"], "completed");
    ratio.push_back(out["sigma_xy"]["mean"].get<double>() / (eta * 0.01));
    // In this limit nearly all the shear stress is hydrodynamic.
    EXPECT_GT(out["lubrication_sigma_xy"]["mean"].get<double>(), 0.9 * out["sigma_xy"]["mean"].get<double>());
    EXPECT_NEAR(out["stokes_number"]["mean"].get<double>(), 0.01 / eta, 1e-12);
  }
  EXPECT_GT(ratio[0], 1.0);  // far above the solvent's own scale
  EXPECT_NEAR(ratio[1] / ratio[0], 1.0, 0.05) << ratio[0] << " " << ratio[1];
}

namespace {
// A dense sheared wet state (N = 300, phi = 0.58, eta = 1) after a short run, and one implicit
// solve over dt on a copy of it with the given settings.
struct SolveResult {
  LubricationStepStats stats;
  std::vector<Body> body;
};

class DenseWetState : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Scene s = packed_scene(300, 0.58, 0.01, 11);
    Scene::Lubrication l;
    l.viscosity = 1.0;
    s.lubrication = l;
    sim_ = new Simulation(s);
    sim_->prepare();
    for (int k = 0; k < 1500; ++k) sim_->step(false);
  }
  static void TearDownTestSuite() {
    delete sim_;
    sim_ = nullptr;
  }
  static SolveResult solve(double tolerance, LubricationParams::Preconditioner pc) {
    LubricationParams lp;
    lp.viscosity = 1.0;
    lp.tolerance = tolerance;
    lp.preconditioner = pc;
    lp.max_iterations = 10000;
    SqueezeLubrication lub(lp);
    ParticleState p = sim_->particles();
    SolveResult r;
    const double dt = sim_->scene().run.dt;
    lub.implicit_update(p, sim_->box(), sim_->neighbors(), dt, true, r.stats, dt);
    r.body = p.body;
    return r;
  }
  static Simulation* sim_;
};
Simulation* DenseWetState::sim_ = nullptr;
}  // namespace

TEST_F(DenseWetState, ToleranceBoundsTheErrorOfTheLubricationStress) {
  using PC = LubricationParams::Preconditioner;
  const SolveResult exact = solve(1e-10, PC::SymmetricGaussSeidel);
  ASSERT_GT(exact.stats.pairs, 300);
  ASSERT_LE(exact.stats.residual, 1e-10);
  // Sigma_xy and Sigma_yy of the lubrication (virial xy and yy) at the default tolerance 1e-2
  // and at 1e-1 against the converged solve: measured 1e-4 .. 2e-3 at 1e-2 and up to 2% at
  // 1e-1 (docs/stability.md section 3); the bounds leave room for other states.
  for (PC pc : {PC::BlockJacobi, PC::SymmetricGaussSeidel}) {
    for (double tol : {1e-2, 1e-1}) {
      const SolveResult r = solve(tol, pc);
      EXPECT_LE(r.stats.residual, tol);
      const double bound = tol <= 1e-2 ? 1e-2 : 5e-2;
      EXPECT_NEAR(r.stats.virial[3] / exact.stats.virial[3], 1.0, bound) << "tolerance " << tol;
      EXPECT_NEAR(r.stats.virial[4] / exact.stats.virial[4], 1.0, bound) << "tolerance " << tol;
    }
  }
}

TEST_F(DenseWetState, BothPreconditionersReachTheSameSolution) {
  using PC = LubricationParams::Preconditioner;
  const SolveResult a = solve(1e-10, PC::BlockJacobi), b = solve(1e-10, PC::SymmetricGaussSeidel);
  EXPECT_GT(a.stats.iterations, b.stats.iterations);  // Gauss-Seidel: fewer, dearer iterations
  double dmax = 0, vmax = 0;
  for (std::size_t i = 0; i < a.body.size(); ++i) {
    dmax = std::max({dmax, std::fabs(a.body[i].vx - b.body[i].vx), std::fabs(a.body[i].vy - b.body[i].vy),
                     std::fabs(a.body[i].vz - b.body[i].vz)});
    vmax = std::max({vmax, std::fabs(a.body[i].vy), std::fabs(a.body[i].vz)});
  }
  EXPECT_LT(dmax, 1e-6 * vmax);
  EXPECT_NEAR(a.stats.virial[3] / b.stats.virial[3], 1.0, 1e-6);
}
