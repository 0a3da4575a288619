// Bad scenes give an error that names the field and the allowed range, and grains exits
// non-zero; good scenes are normalised (1 and 1.0 alike, defaults filled in).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "core/error.hpp"
#include "scene/scene.hpp"
#include "scene/schema_validator.hpp"

using namespace grains;

namespace {
nlohmann::json good() {
  return nlohmann::json::parse(R"({
    "particles": {"count": 2000, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 7},
    "contact":   {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
    "protocol":  {"type": "fixed_volume", "phi": 0.58, "shear_rate": 1e-3},
    "run":       {"dt": 0.01, "transient_strain": 1.0, "measure_strain": 4.0, "sample_every_strain": 0.01},
    "threads": 1})");
}

std::string error_of(const nlohmann::json& doc) {
  try {
    load_scene(doc);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void expect_error(const nlohmann::json& doc, const std::vector<std::string>& parts) {
  const std::string msg = error_of(doc);
  ASSERT_FALSE(msg.empty()) << "accepted: " << doc.dump();
  for (const std::string& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}
}  // namespace

TEST(SceneValidation, GoodSceneLoadsWithDefaults) {
  const Scene s = load_scene(good());
  EXPECT_EQ(s.particles.count, 2000);
  EXPECT_DOUBLE_EQ(s.run.skin, 0.3);
  EXPECT_TRUE(s.json["run"].contains("skin"));
  EXPECT_DOUBLE_EQ(s.contact.tangential_stiffness_ratio, 2.0 / 7.0);
}

TEST(SceneValidation, IntegersAndFloatsNormaliseToTheSchemaType) {
  nlohmann::json a = good(), b = good();
  a["particles"]["count"] = 2000.0;
  a["contact"]["stiffness"] = 1;
  EXPECT_EQ(load_scene(a).json.dump(), load_scene(b).json.dump());
}

TEST(SceneValidation, MissingFieldIsNamed) {
  nlohmann::json d = good();
  d["protocol"].erase("phi");
  expect_error(d, {"scene.protocol.phi", "missing", "0.01 <= value <= 0.74"});
}

TEST(SceneValidation, WrongTypeIsNamed) {
  nlohmann::json d = good();
  d["particles"]["count"] = "many";
  expect_error(d, {"scene.particles.count", "integer", "2 <= value"});
}

TEST(SceneValidation, PhiOutOfRangeIsNamedWithItsRange) {
  nlohmann::json d = good();
  d["protocol"]["phi"] = 0.9;
  expect_error(d, {"scene.protocol.phi", "0.9", "0.01 <= value <= 0.74"});
}

TEST(SceneValidation, NegativeStiffnessIsNamedWithItsRange) {
  nlohmann::json d = good();
  d["contact"]["stiffness"] = -1.0;
  expect_error(d, {"scene.contact.stiffness", "0 < value"});
}

TEST(SceneValidation, UnknownKeyIsNamedWithTheAllowedKeys) {
  nlohmann::json d = good();
  d["contact"]["stifness"] = 1.0;
  expect_error(d, {"scene.contact.stifness", "unknown key", "stiffness", "friction"});
  nlohmann::json e = good();
  e["lubrikation"] = nlohmann::json::object();
  expect_error(e, {"scene.lubrikation", "unknown key"});
}

TEST(SceneValidation, UnknownProtocolTypeIsNamed) {
  nlohmann::json d = good();
  d["protocol"]["type"] = "fixed_pressure";
  expect_error(d, {"scene.protocol.type", "one of", "fixed_volume"});
}

TEST(SceneValidation, LubricationSolverOptionsHaveDefaultsAndNamedRanges) {
  nlohmann::json d = good();
  d["lubrication"] = {{"viscosity", 1.0}};
  const Scene s = load_scene(d);
  ASSERT_TRUE(s.lubrication.has_value());
  EXPECT_EQ(s.lubrication->implicit_solve, "once_per_step");
  EXPECT_EQ(s.lubrication->preconditioner, "block_jacobi");
  EXPECT_DOUBLE_EQ(s.lubrication->tolerance, 1e-2);
  nlohmann::json e = d;
  e["lubrication"]["implicit_solve"] = "twice";
  expect_error(e, {"scene.lubrication.implicit_solve", "one of", "once_per_step", "each_half_kick"});
  nlohmann::json f = d;
  f["lubrication"]["preconditioner"] = "multigrid";
  expect_error(f, {"scene.lubrication.preconditioner", "one of", "block_jacobi", "gauss_seidel"});
  nlohmann::json g = d;
  g["lubrication"]["tolerance"] = 0.5;
  expect_error(g, {"scene.lubrication.tolerance", "value <= 0.1"});
}

TEST(SceneValidation, PhysicsChecksNameTheField) {
  nlohmann::json d = good();
  d["particles"]["number_fractions"] = {0.5, 0.6};
  expect_error(d, {"scene.particles.number_fractions", "sums to 1.1"});
  nlohmann::json e = good();
  e["particles"]["count"] = 10;
  expect_error(e, {"scene.particles.count", "too small for the minimum image"});
  nlohmann::json f = good();
  f["run"]["dt"] = 5.0;
  expect_error(f, {"scene.run.dt", "stability limit"});
  nlohmann::json g = good();
  g["contact"]["stiffness"] = 1e4;  // contacts 100x faster: the limit drops to ~0.023
  g["run"]["dt"] = 0.05;
  expect_error(g, {"scene.run.dt", "allowed: dt <"});
}

TEST(SceneValidation, NotJsonGivesLineAndColumn) {
  try {
    parse_json_text("{\n  \"particles\": {\"count\": 20,,}\n}", "scene file 'x.json'");
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("not valid JSON"), std::string::npos) << m;
    EXPECT_NE(m.find("line 2"), std::string::npos) << m;
  }
}

namespace {
int run_grains(const std::string& args, std::string& stderr_text) {
  const std::string err = ::testing::TempDir() + "/grains_stderr.txt";
  const int rc = std::system((std::string(GRAINS_EXE) + " " + args + " > /dev/null 2> " + err).c_str());
  std::ifstream in(err);
  stderr_text.assign(std::istreambuf_iterator<char>(in), {});
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}
}  // namespace

TEST(SceneValidation, CommandLineExitsNonZeroWithTheMessage) {
  const std::string path = ::testing::TempDir() + "/bad_scene.json";
  nlohmann::json d = good();
  d["protocol"]["phi"] = 0.9;
  std::ofstream(path) << d.dump();
  std::string err;
  EXPECT_EQ(run_grains("run " + path, err), 2);
  EXPECT_NE(err.find("scene.protocol.phi"), std::string::npos) << err;
  std::ofstream(path) << "{ not json";
  EXPECT_EQ(run_grains("run " + path, err), 2);
  EXPECT_NE(err.find("not valid JSON"), std::string::npos) << err;
  EXPECT_EQ(run_grains("run /nonexistent/scene.json", err), 2);
  EXPECT_NE(err.find("cannot read"), std::string::npos) << err;
}

TEST(SceneValidation, TheSceneAsRunReloadsToItself) {
  // Defaults are normalised like given values, so scene.json (the scene as run) reads back
  // to exactly the same scene: a resumed run must recognise its checkpoint.
  const Scene once = load_scene(good());
  const Scene twice = load_scene(nlohmann::json::parse(once.json.dump()));
  EXPECT_EQ(once.json.dump(), twice.json.dump());
  EXPECT_TRUE(once.json["run"]["progress_every_seconds"].is_number_float());
}

TEST(SceneValidation, AbsentTimeStepIsChosenFromTheContactTimeAndSaysSo) {
  nlohmann::json doc = good();
  doc["run"].erase("dt");
  const Scene s = load_scene(doc);
  const TimeStepLimits lim = contact_time_step_limits(s);
  EXPECT_TRUE(s.run.dt_chosen);
  EXPECT_NEAR(s.run.dt, lim.contact_time / kStepsPerContact, 1e-3 * s.run.dt);  // 4 digits
  EXPECT_LE(s.run.dt, lim.recommended);  // rounded down, never above the accurate range
  EXPECT_EQ(s.json["run"]["dt"].get<double>(), s.run.dt);
  EXPECT_NE(s.json["run"]["dt_rule"].get<std::string>().find("contact_time/100"), std::string::npos);
  EXPECT_TRUE(scene_warnings(s).empty());
  // The contact time scales as sqrt(m/k): a stiffer contact gets a proportionally smaller step.
  doc["contact"]["stiffness"] = 100.0;
  const Scene stiff = load_scene(doc);
  EXPECT_NEAR(stiff.run.dt / s.run.dt, 0.1, 1e-3);
  // The scene as run loads back to itself, with its dt now given (and still marked chosen).
  const Scene again = load_scene(s.json);
  EXPECT_EQ(again.json.dump(), s.json.dump());
  EXPECT_TRUE(again.run.dt_chosen);
  // Wet, implicit: the lubrication scheme's own accurate limit, t_c / 116 (docs/stability.md).
  doc = good();
  doc["run"].erase("dt");
  doc["lubrication"] = {{"viscosity", 1.0}};
  const Scene wet = load_scene(doc);
  EXPECT_NEAR(wet.run.dt, lim.contact_time / 116.0, 1e-3 * wet.run.dt);
  EXPECT_NE(wet.json["run"]["dt_rule"].get<std::string>().find("implicit lubrication"), std::string::npos);
  // Wet, explicit: a quarter of the one-pair stability limit, which then runs without refusal.
  doc["lubrication"]["scheme"] = "explicit";
  const Scene wet_explicit = load_scene(doc);
  EXPECT_NEAR(wet_explicit.run.dt, 0.25 * explicit_lubrication_time_step_limit(wet_explicit), 1e-3 * wet_explicit.run.dt);
  // A given dt beyond the accurate range runs, with a warning naming the field and the range.
  doc = good();
  doc["run"]["dt"] = 0.2;
  const Scene coarse = load_scene(doc);
  EXPECT_FALSE(coarse.run.dt_chosen);
  ASSERT_EQ(scene_warnings(coarse).size(), 1u);
  EXPECT_NE(scene_warnings(coarse)[0].find("scene.run.dt"), std::string::npos);
  EXPECT_NE(scene_warnings(coarse)[0].find("accurate range"), std::string::npos);
}
