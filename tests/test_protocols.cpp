// The controllers: fixed normal stress holds its set point from a start far away, fixed
// shear stress holds its set point, and a jammed packing under fixed shear stress arrests.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "protocols/fixed_normal_stress.hpp"
#include "run/runner.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {
void check_holds_the_set_point_from_a_far_start(Scene s) {
  s.run.transient_strain = 0.5;
  s.run.measure_strain = 2.0;
  s.run.sample_every_strain = 0.01;
  Runner r(s, RunOptions{"", 0, false, 5, ""});
  const nlohmann::json out = r.run();
  EXPECT_EQ(out["outcome"], "completed");
  const nlohmann::json& sp = out["set_point"];
  EXPECT_TRUE(sp["startup_settled"].get<bool>()) << sp.dump();
  EXPECT_LT(sp["startup_end_strain"].get<double>(), 1.5);  // settles within a bounded strain
  // A 300-particle box fluctuates by ~10% rms; the integral controller holds the mean to a few
  // per cent of that (0.2% for the realisation here), so 3% leaves room for round-off changes.
  EXPECT_LT(std::fabs(sp["mean_relative_deviation"].get<double>()), 0.03) << sp.dump();
  EXPECT_NEAR(out["sigma_yy"]["mean"].get<double>(), 1e-3, 3 * out["sigma_yy"]["stderr"].get<double>() + 1e-5);
  // The packing compacted well beyond the start; phi has an error bar.
  EXPECT_GT(out["phi"]["mean"].get<double>(), 0.56);
  EXPECT_GT(out["phi"]["stderr"].get<double>(), 0.0);
  EXPECT_GT(out["mu"]["mean"].get<double>(), 0.2);
  // The measured window starts after start-up plus the transient.
  EXPECT_NEAR(out["measure_start_strain"].get<double>(), sp["startup_end_strain"].get<double>() + 0.5, 0.02);
  EXPECT_EQ(sp["volume_step_capped_measured_actions"], 0);
}
}  // namespace

TEST(FixedNormalStress, HoldsTheSetPointFromAFarStart) {
  // Start at phi = 0.52, far below what Sigma_yy = 1e-3 needs at I = 0.06 (about 0.59).
  // The default (relative) controller at its default gains.
  const Scene s = normal_stress_scene(300, 1e-3, 2e-3, 0.52);
  check_holds_the_set_point_from_a_far_start(s);
}

TEST(FixedNormalStress, PaperControllerHoldsTheSetPointFromAFarStart) {
  // The paper's law. A small box fluctuates strongly (rms of Sigma_yy/SP - 1 ~ 0.4), so it needs
  // a livelier alpha than the paper's 0.1 (which suits N = 2000 at slow rates).
  Scene s = normal_stress_scene(300, 1e-3, 2e-3, 0.52);
  auto& p = s.protocol.get<FixedNormalStressSpec>();
  p.controller = "paper";
  p.gain = 5.0;
  p.startup_gain = 50.0;
  check_holds_the_set_point_from_a_far_start(s);
}

namespace {
// A box of particles and a constant synthetic stress, to watch the controller's law alone.
struct LawProbe {
  ParticleState p;
  LeesEdwardsBox box{20, 20, 20, 0, 1e-3};
  LawProbe() {
    add_particle(p, 5, 4, 5, 1.0);
    add_particle(p, 12, 15, 7, 1.4);
  }
};
StressTensor stress_with_sigma_yy(double syy) {
  StressTensor t;
  t.sigma[4] = -syy;  // Sigma_yy = -sigma_yy (MODEL.md §7)
  return t;
}
}  // namespace

TEST(FixedNormalStress, RelativeLawActsEveryKStepsWithDlnVEqualGTimesErrorTimesStrain) {
  FixedNormalStress::Params q;
  q.sigma_yy = 1e-3;
  q.shear_rate = 1e-3;
  q.gain_per_strain = 0.4;
  q.control_every = 5;
  q.max_relative_volume_step = 1.0;
  q.startup_max_strain = 0;  // no start-up: the measuring law at once
  FixedNormalStress c(q);
  LawProbe t;
  c.start(t.box);
  const double dt = 0.02;
  const StressTensor high = stress_with_sigma_yy(1.25e-3);  // e = +0.25
  const double ly0 = t.box.ly, y0 = t.p.body[1].y, vx0 = t.p.body[1].vx;
  for (int k = 0; k < 4; ++k) {
    EXPECT_FALSE(c.needs_stress_this_step());
    EXPECT_FALSE(c.changes_state_this_step());
    c.update(t.p, t.box, nullptr, dt);
    EXPECT_EQ(t.box.ly, ly0);
  }
  ASSERT_TRUE(c.needs_stress_this_step());
  c.update(t.p, t.box, &high, dt);
  // d ln V = g e (strain since the last action) = 0.4 * 0.25 * 5 * 1e-3 * 0.02.
  EXPECT_NEAR(std::log(t.box.ly / ly0), 0.4 * 0.25 * 5 * 1e-3 * dt, 1e-15);
  // Affine in y, v_x shifted with the imposed flow.
  EXPECT_NEAR(t.p.body[1].y / y0, t.box.ly / ly0, 1e-14);
  EXPECT_NEAR(t.p.body[1].vx - vx0, 1e-3 * (t.p.body[1].y - y0), 1e-18);
  // A low stress by the same relative amount shrinks the box by the same factor: no bias
  // between up and down in ln V.
  const StressTensor low = stress_with_sigma_yy(0.75e-3);
  const double ly1 = t.box.ly;
  for (int k = 0; k < 4; ++k) c.update(t.p, t.box, nullptr, dt);
  c.update(t.p, t.box, &low, dt);
  EXPECT_NEAR(std::log(t.box.ly / ly1), -0.4 * 0.25 * 5 * 1e-3 * dt, 1e-15);
  EXPECT_NEAR(t.box.ly, ly0, 1e-12 * ly0);
  EXPECT_EQ(c.report()["actions"], 2);
}

TEST(FixedNormalStress, CappedActionsAreSymmetricAndCounted) {
  FixedNormalStress::Params q;
  q.sigma_yy = 1e-3;
  q.shear_rate = 1e-2;
  q.max_relative_volume_step = 1e-6;
  q.startup_max_strain = 0;
  FixedNormalStress c(q);
  LawProbe t;
  c.start(t.box);
  const double ly0 = t.box.ly;
  const StressTensor high = stress_with_sigma_yy(5e-3), low = stress_with_sigma_yy(0.0);
  c.update(t.p, t.box, &high, 0.1);
  EXPECT_NEAR(std::log(t.box.ly / ly0), 1e-6, 1e-15);
  c.update(t.p, t.box, &low, 0.1);
  EXPECT_NEAR(t.box.ly, ly0, 1e-12);
  EXPECT_EQ(c.report()["volume_step_capped_actions"], 2);
}

TEST(FixedNormalStress, DefaultIntervalIsHalfAContactTimeAndAtMostAThousandthOfStrain) {
  EXPECT_EQ(FixedNormalStress::default_control_every(0.01, 4.66, 1e-5), 233);   // t_c / 2
  EXPECT_EQ(FixedNormalStress::default_control_every(0.01, 4.66, 1e-3), 100);   // 1e-3 strain
  EXPECT_EQ(FixedNormalStress::default_control_every(0.1, 4.66, 1e-2), 1);      // every step
  EXPECT_EQ(FixedNormalStress::default_control_every(0.4, 4.66, 1e-6), 5);
}

TEST(FixedNormalStress, EachControllerRefusesTheOthersGains) {
  nlohmann::json scene = {{"particles", {{"count", 300}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1}}},
                          {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
                          {"protocol", {{"type", "fixed_normal_stress"}, {"sigma_yy", 1e-3}, {"shear_rate", 1e-3}, {"gain", 2.0}}},
                          {"run", {{"transient_strain", 0.1}, {"measure_strain", 0.1}}}};
  try {
    load_scene(scene);
    ADD_FAILURE() << "a paper gain with the relative controller was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.protocol.gain"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("controller \"paper\""), std::string::npos) << e.what();
  }
  scene["protocol"]["controller"] = "paper";
  const Scene paper = load_scene(scene);
  EXPECT_EQ(paper.protocol.get<FixedNormalStressSpec>().gain, 2.0);
  EXPECT_EQ(paper.json["protocol"]["startup_gain"], 10.0);
  EXPECT_FALSE(paper.json["protocol"].contains("gain_per_strain"));
  scene["protocol"]["gain_per_strain"] = 1.0;
  EXPECT_THROW(load_scene(scene), InputError);
  scene["protocol"].erase("gain");
  scene["protocol"].erase("controller");
  const Scene relative = load_scene(scene);
  EXPECT_EQ(relative.protocol.get<FixedNormalStressSpec>().gain_per_strain, 1.0);
  EXPECT_EQ(relative.json["protocol"]["startup_gain_per_strain"], 2.0);
  // The scene as run loads back to itself.
  EXPECT_EQ(load_scene(relative.json).json.dump(), relative.json.dump());
}

TEST(FixedNormalStress, RemapKeepsThePeculiarVelocitiesAndTheTrueShearRate) {
  Scene s = normal_stress_scene(300, 1e-3, 1e-2, 0.55);
  Simulation sim(s);
  sim.prepare();
  const double ly0 = sim.box().ly;
  for (int k = 0; k < 2000; ++k) sim.step(false);
  EXPECT_NE(sim.box().ly, ly0);  // the box moved
  EXPECT_DOUBLE_EQ(sim.box().shear_rate, 1e-2);
  EXPECT_NEAR(sim.strain(), 2000 * 0.01 * 1e-2, 1e-12);
  for (const Body& b : sim.particles().body) {
    EXPECT_GE(b.y, 0.0);
    EXPECT_LT(b.y, sim.box().ly);
  }
}

TEST(FixedShearStress, HoldsTheSetPoint) {
  // Below jamming the flow curve is monotonic: the rate settles where Sigma_xy = SP.
  Scene s = shear_stress_scene(300, 0.55, 2e-4, 1e-2, 0.05);
  s.run.transient_strain = 1.0;
  s.run.measure_strain = 2.0;
  Runner r(s, RunOptions{"", 0, false, 5, ""});
  const nlohmann::json out = r.run();
  EXPECT_EQ(out["outcome"], "completed");
  EXPECT_FALSE(out["set_point"]["arrested"].get<bool>());
  EXPECT_LT(std::fabs(out["set_point"]["mean_relative_deviation"].get<double>()), 0.05) << out["set_point"].dump();
  EXPECT_NEAR(out["sigma_xy"]["mean"].get<double>(), 2e-4, 0.1 * 2e-4);
  EXPECT_GT(out["shear_rate"]["mean"].get<double>(), 0.0);
  EXPECT_GT(out["shear_rate"]["stderr"].get<double>(), 0.0);
}

TEST(FixedShearStress, JammedPackingArrestsAndSaysSo) {
  // phi = 0.65 is jammed: elastic loading reaches the small set point with almost no
  // strain, the controller drives the rate to zero and the run reports the arrest.
  Scene s = shear_stress_scene(300, 0.65, 1e-5, 1e-3, 0.5);
  s.run.transient_strain = 0.5;
  s.run.measure_strain = 2.0;
  Runner r(s, RunOptions{"", 0, false, 5, ""});
  const nlohmann::json out = r.run();
  EXPECT_EQ(out["outcome"], "arrested") << out["set_point"].dump();
  EXPECT_TRUE(out["set_point"]["arrested"].get<bool>());
  EXPECT_LT(out["set_point"]["arrest_mean_shear_rate"].get<double>(), 1e-5);
  EXPECT_LT(out["strain"].get<double>(), 0.5);
}
