// campaign::protocol_parameters: the one reader of a job's protocol parameters (cost model,
// analysis state points, protocol checks), for every protocol and its aliases.
#include <gtest/gtest.h>

#include "campaign/job_parameters.hpp"

namespace grains::campaign {
namespace {

TEST(JobParameters, EachProtocolNamesItsRateVolumeFractionAndHeldStress) {
  const ProtocolParameters v = protocol_parameters({{"protocol", {{"type", "fixed_volume"}, {"phi", 0.6}, {"shear_rate", 1e-3}}}});
  EXPECT_EQ(v.type, "fixed_volume");
  EXPECT_EQ(v.shear_rate, 1e-3);
  EXPECT_EQ(v.phi, 0.6);
  EXPECT_EQ(v.held_stress(), "");
  EXPECT_EQ(v.held_set_point(), 0.0);

  const ProtocolParameters n = protocol_parameters(
      {{"protocol", {{"type", "fixed_normal_stress"}, {"sigma_yy", 1.6e-3}, {"shear_rate", 1e-5}, {"start_phi", 0.5}}}});
  EXPECT_EQ(n.phi, 0.5) << "fixed normal stress: phi is where it starts";
  EXPECT_EQ(n.shear_rate, 1e-5);
  EXPECT_EQ(n.held_stress(), "sigma_yy");
  EXPECT_EQ(n.held_set_point(), 1.6e-3);

  // Fixed shear stress: the rate is the initial one; the protocol object alone works too.
  const ProtocolParameters s = protocol_parameters(
      nlohmann::json{{"type", "fixed_shear_stress"}, {"sigma_xy", 4e-4}, {"initial_shear_rate", 1e-4}, {"phi", 0.59}});
  EXPECT_EQ(s.shear_rate, 1e-4);
  EXPECT_EQ(s.phi, 0.59);
  EXPECT_EQ(s.held_stress(), "sigma_xy");
  EXPECT_EQ(s.held_set_point(), 4e-4);

  const ProtocolParameters none = protocol_parameters(nlohmann::json::object());
  EXPECT_EQ(none.type, "");
  EXPECT_EQ(none.shear_rate, 0.0);
}

}  // namespace
}  // namespace grains::campaign
