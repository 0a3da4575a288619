// The protocol type (scene/protocol_spec.hpp): each protocol's own parameters, read strictly
// from a scene and leniently from a stored one, with the schema's defaults, and the answers the
// rest of the code asks of a protocol.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "protocols/protocol.hpp"
#include "scene/scene.hpp"

namespace grains {
namespace {

nlohmann::json scene_with(const nlohmann::json& protocol) {
  return {{"particles", {{"count", 200}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1}}},
          {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
          {"protocol", protocol},
          {"run", {{"transient_strain", 0.1}, {"measure_strain", 0.1}}}};
}

TEST(ProtocolSpec, EachFieldsDefaultIsTheSchemasAndAStoredProtocolLackingItReadsTheSame) {
  // Only the required fields: the schema (and the engine, for the controller's gains) fill in the
  // rest, and they must equal the struct's defaults, which ProtocolSpec::read gives a stored
  // protocol object that lacks them.
  const nlohmann::json fns = {{"type", "fixed_normal_stress"}, {"sigma_yy", 2e-3}, {"shear_rate", 1e-3}};
  const Scene n = load_scene(scene_with(fns));
  const auto& loaded = n.protocol.get<FixedNormalStressSpec>();
  const auto stored = ProtocolSpec::read(fns);
  ASSERT_TRUE(stored);
  for (const FixedNormalStressSpec* p : {&loaded, &stored->get<FixedNormalStressSpec>()}) {
    const FixedNormalStressSpec d;
    EXPECT_EQ(p->sigma_yy, 2e-3);
    EXPECT_EQ(p->shear_rate, 1e-3);
    EXPECT_EQ(p->start_phi, d.start_phi);
    EXPECT_EQ(p->controller, d.controller);
    EXPECT_EQ(p->gain_per_strain, d.gain_per_strain);
    EXPECT_EQ(p->startup_gain_per_strain, d.startup_gain_per_strain);
    EXPECT_EQ(p->control_every_steps, d.control_every_steps);
    EXPECT_EQ(p->startup_tolerance, d.startup_tolerance);
    EXPECT_EQ(p->startup_max_strain, d.startup_max_strain);
  }
  EXPECT_EQ(n.json["protocol"]["start_phi"], 0.58);  // the schema's, as the scene as run names it

  const nlohmann::json fss = {{"type", "fixed_shear_stress"}, {"phi", 0.57}, {"sigma_xy", 1e-4}};
  const Scene s = load_scene(scene_with(fss));
  const auto& ls = s.protocol.get<FixedShearStressSpec>();
  const auto rs = ProtocolSpec::read(fss);
  ASSERT_TRUE(rs);
  for (const FixedShearStressSpec* p : {&ls, &rs->get<FixedShearStressSpec>()}) {
    const FixedShearStressSpec d;
    EXPECT_EQ(p->phi, 0.57);
    EXPECT_EQ(p->sigma_xy, 1e-4);
    EXPECT_EQ(p->initial_shear_rate, d.initial_shear_rate);
    EXPECT_EQ(p->gain, d.gain);
    EXPECT_EQ(p->arrest_fraction, d.arrest_fraction);
    EXPECT_EQ(p->arrest_window_strain, d.arrest_window_strain);
  }
  // The paper's controller's gains: the engine's defaults, written into the scene as run.
  nlohmann::json paper = fns;
  paper["controller"] = "paper";
  const Scene p = load_scene(scene_with(paper));
  EXPECT_EQ(p.protocol.get<FixedNormalStressSpec>().gain, FixedNormalStressSpec{}.gain);
  EXPECT_EQ(p.json["protocol"]["gain"], FixedNormalStressSpec{}.gain);
  EXPECT_EQ(p.json["protocol"]["startup_gain"], FixedNormalStressSpec{}.startup_gain);
}

TEST(ProtocolSpec, EachProtocolAnswersForItself) {
  const ProtocolSpec v = FixedVolumeSpec{0.6, 1e-3};
  EXPECT_EQ(v.type(), ProtocolType::FixedVolume);
  EXPECT_STREQ(v.name(), "fixed_volume");
  EXPECT_EQ(v.shear_rate(), 1e-3);
  EXPECT_STREQ(v.shear_rate_field(), "shear_rate");
  EXPECT_EQ(v.packing_phi(), 0.6);
  EXPECT_STREQ(v.held_stress(), "");
  EXPECT_EQ(v.held_set_point(), 0.0);
  EXPECT_EQ(v.default_target_quantities(), (std::vector<std::string>{"sigma_xy", "sigma_yy"}));

  FixedNormalStressSpec n;
  n.start_phi = 0.55;
  n.shear_rate = 1e-5;
  n.sigma_yy = 1.6e-3;
  const ProtocolSpec ns = n;
  EXPECT_STREQ(ns.name(), "fixed_normal_stress");
  EXPECT_EQ(ns.shear_rate(), 1e-5);
  EXPECT_EQ(ns.packing_phi(), 0.55);
  EXPECT_STREQ(ns.held_stress(), "sigma_yy");
  EXPECT_EQ(ns.held_set_point(), 1.6e-3);
  EXPECT_EQ(ns.default_target_quantities(), (std::vector<std::string>{"mu", "phi"}));

  FixedShearStressSpec x;
  x.phi = 0.59;
  x.initial_shear_rate = 2e-4;
  x.sigma_xy = 4e-4;
  const ProtocolSpec xs = x;
  EXPECT_EQ(xs.type(), ProtocolType::FixedShearStress);
  EXPECT_EQ(xs.shear_rate(), 2e-4);
  EXPECT_STREQ(xs.shear_rate_field(), "initial_shear_rate");
  EXPECT_EQ(xs.packing_phi(), 0.59);
  EXPECT_STREQ(xs.held_stress(), "sigma_xy");
  EXPECT_EQ(xs.held_set_point(), 4e-4);
  EXPECT_EQ(xs.default_target_quantities(), (std::vector<std::string>{"shear_rate", "sigma_yy"}));

  // The controller a scene makes is the protocol it names.
  for (const nlohmann::json& pr :
       {nlohmann::json{{"type", "fixed_volume"}, {"phi", 0.5}, {"shear_rate", 1e-3}},
        nlohmann::json{{"type", "fixed_normal_stress"}, {"sigma_yy", 1e-3}, {"shear_rate", 1e-3}, {"start_phi", 0.5}},
        nlohmann::json{{"type", "fixed_shear_stress"}, {"phi", 0.5}, {"sigma_xy", 1e-4}}}) {
    const Scene s = load_scene(scene_with(pr));
    EXPECT_EQ(make_protocol(s)->name(), pr["type"].get<std::string>());
    EXPECT_STREQ(s.protocol.name(), pr["type"].get<std::string>().c_str());
  }
}

TEST(ProtocolSpec, AStrictReadNamesTheMissingFieldALenientOneReadsWhatItCan) {
  try {
    ProtocolSpec::from_json({{"type", "fixed_volume"}, {"phi", 0.5}});
    ADD_FAILURE() << "a fixed-volume protocol without a shear rate was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.protocol.shear_rate"), std::string::npos) << e.what();
  }
  try {
    ProtocolSpec::from_json({{"type", "fixed_pressure"}});
    ADD_FAILURE() << "an unknown protocol was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fixed_volume, fixed_normal_stress, fixed_shear_stress"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(ProtocolSpec::read({{"type", "fixed_pressure"}}));
  EXPECT_FALSE(ProtocolSpec::read(nlohmann::json::object()));
  EXPECT_FALSE(ProtocolSpec::read({{"type", "fixed_volume"}, {"phi", "dense"}}));  // a field of the wrong type
  const auto partial = ProtocolSpec::read({{"type", "fixed_volume"}, {"phi", 0.5}});
  ASSERT_TRUE(partial);
  EXPECT_EQ(partial->shear_rate(), 0.0);
  EXPECT_EQ(partial->packing_phi(), 0.5);
  // The other controller's gains are an error in either reading.
  EXPECT_THROW(ProtocolSpec::read({{"type", "fixed_normal_stress"}, {"controller", "relative"}, {"gain", 1.0}}), InputError);
  EXPECT_THROW(ProtocolSpec::from_json({{"type", "fixed_normal_stress"}, {"start_phi", 0.58}, {"shear_rate", 1e-3},
                                        {"sigma_yy", 1e-3}, {"gain", 1.0}}),
               InputError);
  // Except that a stored scene from before the relative controller, with the paper's gains and no
  // controller field, ran the paper's law and reads as it (results/fig1_small, fig4_small).
  const auto old = ProtocolSpec::read({{"type", "fixed_normal_stress"}, {"gain", 0.3}, {"startup_gain", 10.0}});
  ASSERT_TRUE(old);
  const auto* fns = old->get_if<FixedNormalStressSpec>();
  ASSERT_TRUE(fns);
  EXPECT_TRUE(fns->paper());
  EXPECT_EQ(fns->gain, 0.3);
  EXPECT_EQ(fns->startup_gain, 10.0);
}

}  // namespace
}  // namespace grains
