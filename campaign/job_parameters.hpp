#pragma once
// A job's protocol parameters, read from its scene (the normalised scene JSON a store keeps):
// the one place campaign/ (the cost model) and analysis/ (state points, protocol checks) read
// them, so that a protocol's field names and aliases are known once. 0 where the protocol has
// none.
#include <string>

#include <nlohmann/json.hpp>

namespace grains::campaign {

struct ProtocolParameters {
  std::string type;      // fixed_volume | fixed_normal_stress | fixed_shear_stress
  double shear_rate = 0;  // imposed (fixed_volume, fixed_normal_stress) or initial (fixed_shear_stress)
  double phi = 0;        // fixed_volume, fixed_shear_stress: imposed; fixed_normal_stress: start_phi
  double sigma_yy = 0;   // fixed_normal_stress: its set point
  double sigma_xy = 0;   // fixed_shear_stress: its set point
  // The stress the protocol holds ("sigma_yy", "sigma_xy"), "" for fixed volume; its set point.
  std::string held_stress() const;
  double held_set_point() const;
};

// From a scene, or from its "protocol" object.
ProtocolParameters protocol_parameters(const nlohmann::json& scene_or_protocol);

}  // namespace grains::campaign
