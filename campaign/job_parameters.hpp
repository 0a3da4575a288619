#pragma once
// A job's protocol parameters, read from its scene (the normalised scene JSON a store keeps):
// the one helper campaign/ (the cost model) and analysis/ (state points, protocol checks) use.
// It parses with the engine's ProtocolSpec (scene/protocol_spec.hpp), so each protocol's field
// names are known in one place; this is the flat view the analyses tabulate, 0 where the protocol
// has none.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "scene/protocol_spec.hpp"

namespace grains::campaign {

struct ProtocolParameters {
  std::string type;       // fixed_volume | fixed_normal_stress | fixed_shear_stress
  double shear_rate = 0;  // imposed (fixed_volume, fixed_normal_stress) or initial (fixed_shear_stress)
  double phi = 0;         // fixed_volume, fixed_shear_stress: imposed; fixed_normal_stress: start_phi
  double sigma_yy = 0;    // fixed_normal_stress: its set point
  double sigma_xy = 0;    // fixed_shear_stress: its set point
  std::optional<ProtocolSpec> spec;  // what the fields are read from; empty: no known protocol
  // The stress the protocol holds ("sigma_yy", "sigma_xy"), "" for fixed volume; its set point.
  std::string held_stress() const { return spec ? spec->held_stress() : ""; }
  double held_set_point() const { return spec ? spec->held_set_point() : 0.0; }
};

ProtocolParameters protocol_parameters(const ProtocolSpec& spec);
// From a scene, or from its "protocol" object (ProtocolSpec::read: fields it lacks take their
// defaults; all empty when it names no known protocol).
ProtocolParameters protocol_parameters(const nlohmann::json& scene_or_protocol);

}  // namespace grains::campaign
