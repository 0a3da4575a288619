// The fast members of the stability suite (tests/stability/suite.json): each stiff or extreme
// scene either runs with sane invariants (finite, overlaps bounded, energy balance closed),
// or is refused up front, or is stopped with a diagnosis — exactly as the suite states.
// scripts/stability_suite.py runs every member through the executable and prints the table.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "core/error.hpp"
#include "run/runner.hpp"
#include "scene/scene.hpp"

using namespace grains;

namespace {
nlohmann::json suite() {
  std::ifstream in(std::string(GRAINS_SOURCE_DIR) + "/tests/stability/suite.json");
  return nlohmann::json::parse(in);
}

bool all_finite(const nlohmann::json& j) {
  if (j.is_number_float()) return std::isfinite(j.get<double>());
  if (j.is_structured())
    for (const auto& v : j)
      if (!all_finite(v)) return false;
  return true;
}

class StabilitySuite : public ::testing::TestWithParam<std::string> {};
}  // namespace

TEST_P(StabilitySuite, OutcomeIsTheStatedOne) {
  const nlohmann::json s = suite();
  nlohmann::json member;
  for (const auto& m : s["members"])
    if (m["name"] == GetParam()) member = m;
  ASSERT_FALSE(member.is_null());
  nlohmann::json doc = s["base"];
  for (const auto& [pointer, value] : member["set"].items()) doc[nlohmann::json::json_pointer(pointer)] = value;
  const std::string expect = member["expect"];
  std::string observed, message;
  nlohmann::json summary;
  try {
    const Scene scene = load_scene(doc);
    Runner runner(scene, RunOptions{"", 1, false, 0, ""});
    summary = runner.run();
    observed = "runs";
  } catch (const InputError& e) {
    observed = "refused";
    message = e.what();
  } catch (const InstabilityError& e) {
    observed = "stopped";
    message = e.what();
  }
  ASSERT_EQ(observed, expect) << member["why"] << "\n" << message;
  if (member.contains("message")) {
    EXPECT_NE(message.find(member["message"].get<std::string>()), std::string::npos) << message;
  }
  if (observed != "runs") return;
  EXPECT_TRUE(all_finite(summary));
  EXPECT_LT(summary["max_overlap_ratio"].get<double>(), 0.5);
  const double tolerance = member.value("energy_tolerance", 0.01);
  EXPECT_LT(std::fabs(summary["energy_balance"]["relative_residual"].get<double>()), tolerance)
      << summary["energy_balance"].dump();
  EXPECT_GT(summary["energy_balance"]["dissipation"].get<double>(), -1e-12);
  if (member.contains("warning")) {
    bool found = false;
    for (const auto& w : summary["warnings"]) found |= w.get<std::string>().find(member["warning"].get<std::string>()) != std::string::npos;
    EXPECT_TRUE(found) << summary["warnings"].dump();
  }
}

INSTANTIATE_TEST_SUITE_P(Members, StabilitySuite, ::testing::ValuesIn([] {
                           std::vector<std::string> names;
                           const nlohmann::json all = suite();
                           for (const auto& m : all["members"])
                             if (m.value("fast", false)) names.push_back(m["name"]);
                           return names;
                         }()),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           std::string n = i.param;
                           for (char& c : n)
                             if (!isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });
