// The controllers: fixed normal stress holds its set point from a start far away, fixed
// shear stress holds its set point, and a jammed packing under fixed shear stress arrests.
#include <gtest/gtest.h>

#include <cmath>

#include "run/runner.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

TEST(FixedNormalStress, HoldsTheSetPointFromAFarStart) {
  // Start at phi = 0.52, far below what Sigma_yy = 1e-3 needs at I = 0.06 (about 0.59).
  // A small box fluctuates strongly (rms of Sigma_yy/SP - 1 ~ 0.4), so it needs a livelier
  // gain than the paper's 0.1 (which suits N = 2000 at slow rates) to track within the window.
  Scene s = normal_stress_scene(300, 1e-3, 2e-3, 0.52);
  s.protocol.gain = 5.0;
  s.protocol.startup_gain = 50.0;
  s.protocol.startup_tolerance = 0.05;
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
