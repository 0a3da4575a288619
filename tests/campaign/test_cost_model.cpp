// The campaign cost model (campaign/cost_model): the prediction's arithmetic against a model
// whose coefficients are set by hand, the phi used for fixed-normal-stress jobs, the schedule of
// job wall times on slots, the model file's round trip and errors, a calibration on this machine
// against a real run, and `grains campaign plan`'s JSON.
#include <cmath>

#include <gtest/gtest.h>

#include "campaign/cost_model.hpp"
#include "campaign_support.hpp"
#include "core/error.hpp"
#include "run/runner.hpp"
#include "scene/scene.hpp"

namespace grains::campaign {
namespace {

CostModel flat_model() {
  CostModel m;
  m.source = "test";
  m.step_ns = {{0.5, 10.0}, {0.6, 20.0}};
  m.builds_per_strain = {{0.5, 100.0}, {0.6, 100.0}};
  m.build_ns = 1000;
  m.sample_ns = 50;
  m.prepare_ns = 5;
  m.wet_factor = 4;
  m.two_thread_speedup = 1.5;
  return m;
}

nlohmann::json scene(double phi, double rate, double dt, double measure) {
  return {{"particles", {{"count", 1000}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1}}},
          {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
          {"protocol", {{"type", "fixed_volume"}, {"phi", phi}, {"shear_rate", rate}}},
          {"run", {{"dt", dt}, {"transient_strain", 1.0}, {"measure_strain", measure}, {"sample_every_strain", 0.01}}}};
}

TEST(CostModel, PredictionIsStepsTimesParticlesTimesTheInterpolatedStepCost) {
  const CostModel m = flat_model();
  const auto c = predict_cost(m, scene(0.55, 1e-3, 0.1, 3.0));
  ASSERT_TRUE(c);
  // 4 strain at 1e-4 strain a step: 40000 steps; 400 samples; 25000 preparation steps.
  EXPECT_DOUBLE_EQ(c->steps.run, 4.0 / 1e-4);
  EXPECT_DOUBLE_EQ(c->steps.samples, 400.0);
  EXPECT_DOUBLE_EQ(c->steps.prepare, 25000.0);
  // 15 ns at phi 0.55 plus the builds: 1000 ns x 100 builds per strain x 1e-4 strain a step.
  EXPECT_NEAR(c->ns_per_particle_step, 15.0 + 1000 * 100 * 1e-4, 1e-9);
  EXPECT_NEAR(c->cpu_seconds, 1e-9 * 1000 * (25000 * 5 + 40000 * 25.0 + 400 * 50), 1e-9);
  // Half the dt: twice the steps (and fewer builds per step).
  const auto half = predict_cost(m, scene(0.55, 1e-3, 0.05, 3.0));
  EXPECT_DOUBLE_EQ(half->steps.run, 2 * c->steps.run);
  // Wet: the step cost times the wet factor; two threads: CPU x 2 / 1.5, wall / 2.
  nlohmann::json wet = scene(0.55, 1e-3, 0.1, 3.0);
  wet["lubrication"] = {{"viscosity", 1.0}};
  EXPECT_NEAR(predict_cost(m, wet)->ns_per_particle_step, 4 * c->ns_per_particle_step, 1e-9);
  nlohmann::json two = scene(0.55, 1e-3, 0.1, 3.0);
  two["threads"] = 2;
  const auto t = predict_cost(m, two);
  EXPECT_NEAR(t->ns_per_particle_step, c->ns_per_particle_step * 2 / 1.5, 1e-9);
  EXPECT_NEAR(t->wall_seconds, t->cpu_seconds / 2, 1e-12);
  // Outside the calibrated phi the end values hold; no rate or dt: no prediction.
  EXPECT_NEAR(predict_cost(m, scene(0.7, 1e-3, 0.1, 3.0))->ns_per_particle_step, 30.0, 1e-9);
  nlohmann::json bad = scene(0.55, 1e-3, 0.1, 3.0);
  bad["run"].erase("dt");
  EXPECT_FALSE(predict_cost(m, bad));
}

TEST(CostModel, FixedNormalStressJobsAreCostedAtTheirEstimatedPhi) {
  // The frictional phi(I, Sigma_yy) of results/fig1_small: 0.593 at (1e-3, small I), 0.633 at
  // (1e-2, small I), 0.44 at I = 0.79, Sigma_yy = 1e-3 (measured 0.592, 0.633, 0.438).
  EXPECT_NEAR(estimated_phi(1e-3, 0.008), 0.592, 0.005);
  EXPECT_NEAR(estimated_phi(1e-2, 0.0025), 0.633, 0.005);
  EXPECT_NEAR(estimated_phi(1e-3, 0.79), 0.438, 0.02);
  nlohmann::json s = scene(0.55, 1e-3, 0.1, 3.0);
  s["protocol"] = {{"type", "fixed_normal_stress"}, {"sigma_yy", 1e-2}, {"shear_rate", 1e-4}};
  const auto c = predict_cost(flat_model(), s);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->phi, estimated_phi(1e-2, 1e-3), 1e-12);
  // The relative controller's start-up: 0.2 strain on top of transient and measurement.
  EXPECT_NEAR(c->steps.strain, 4.2, 1e-12);
}

TEST(CostModel, LongestJobsFirstOntoTheLeastLoadedSlot) {
  EXPECT_DOUBLE_EQ(scheduled_wall_seconds({2, 3, 4, 3}, 2), 6.0);  // 4+2 | 3+3
  EXPECT_DOUBLE_EQ(scheduled_wall_seconds({5, 1, 1}, 8), 5.0);
  EXPECT_DOUBLE_EQ(scheduled_wall_seconds({1, 1, 1, 1}, 1), 4.0);
  EXPECT_DOUBLE_EQ(scheduled_wall_seconds({}, 3), 0.0);
}

TEST(CostModel, ModelFileRoundTripsAndABadOneNamesTheField) {
  const CostModel m = flat_model();
  const CostModel back = CostModel::from_json(m.to_json(), "file");
  EXPECT_EQ(back.to_json().dump(), m.to_json().dump());
  EXPECT_EQ(back.source, "file");
  nlohmann::json j = m.to_json();
  j["step_ns"] = nlohmann::json::array();
  try {
    (void)CostModel::from_json(j, "broken.json");
    ADD_FAILURE() << "an empty step_ns table was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("step_ns"), std::string::npos) << e.what();
  }
  j = m.to_json();
  j.erase("wet_factor");
  EXPECT_THROW((void)CostModel::from_json(j, "broken.json"), InputError);
}

TEST(CostModel, ACalibrationOnThisMachinePredictsARealRun) {
  // A small calibration (N = 300) and a real run of a scene the calibration did not time (phi
  // 0.58, a faster rate, 2 threads not used): predicted and measured CPU seconds agree within a
  // factor 1.6 even on a loaded machine (the campaign check of docs/campaign.md is within 20%).
  const CostModel m = calibrate(300, nullptr);
  ASSERT_EQ(m.step_ns.size(), 4u);
  for (const auto& [phi, ns] : m.step_ns) {
    EXPECT_GT(ns, 1.0) << phi;
    EXPECT_LT(ns, 2000.0) << phi;
  }
  EXPECT_GT(m.wet_factor, 1.5);
  nlohmann::json j = scene(0.58, 5e-3, 0.05, 1.0);
  j["particles"]["count"] = 300;
  j["run"]["transient_strain"] = 0.2;
  const Scene s = load_scene(j);
  const auto c = predict_cost(m, s.json);
  ASSERT_TRUE(c);
  const double t0 = cpu_seconds();
  Runner r(s, RunOptions{"", 1, false, 0, ""});
  (void)r.run();
  const double measured = cpu_seconds() - t0;
  EXPECT_GT(c->cpu_seconds, measured / 1.6) << "predicted " << c->cpu_seconds << " s, measured " << measured << " s";
  EXPECT_LT(c->cpu_seconds, measured * 1.6) << "predicted " << c->cpu_seconds << " s, measured " << measured << " s";
}

TEST(CostModel, PlanPrintsPerJobCpuSecondsAndTheirTotal) {
  testing::ScratchDir dir("plan");
  const std::string model = dir.path() + "/model.json";
  testing::write_json(model, flat_model().to_json());
  const std::string c = testing::write_json(dir.path() + "/c.json", testing::tiny_campaign("plan"));
  std::string out;
  ASSERT_EQ(testing::run_grains({"campaign", "plan", c, "--model", model, "--format", "json", "--cores", "2"},
                                dir.path() + "/plan", &out),
            0)
      << out;
  const nlohmann::json p = nlohmann::json::parse(out);
  double sum = 0;
  for (const auto& j : p["jobs"]) {
    EXPECT_GT(j["cpu_seconds"].get<double>(), 0.0);
    sum += j["cpu_seconds"].get<double>();
  }
  EXPECT_EQ(p["jobs"].size(), 8u);
  EXPECT_NEAR(p["total_cpu_seconds"].get<double>(), sum, 1e-9 * sum);
  EXPECT_EQ(p["cost_model"], model);
  EXPECT_LE(p["wall_seconds"].get<double>(), sum);
  EXPECT_GE(p["wall_seconds"].get<double>(), sum / 2 - 1e-9);
}

}  // namespace
}  // namespace grains::campaign
