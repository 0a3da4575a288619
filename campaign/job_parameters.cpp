#include "campaign/job_parameters.hpp"

namespace grains::campaign {

ProtocolParameters protocol_parameters(const ProtocolSpec& spec) {
  ProtocolParameters p;
  p.type = spec.name();
  p.shear_rate = spec.shear_rate();
  p.phi = spec.packing_phi();
  p.spec = spec;
  if (const auto* f = spec.get_if<FixedNormalStressSpec>()) p.sigma_yy = f->sigma_yy;
  if (const auto* f = spec.get_if<FixedShearStressSpec>()) p.sigma_xy = f->sigma_xy;
  return p;
}

ProtocolParameters protocol_parameters(const nlohmann::json& scene) {
  const bool whole = scene.is_object() && scene.contains("protocol") && scene["protocol"].is_object();
  const std::optional<ProtocolSpec> spec = ProtocolSpec::read(whole ? scene["protocol"] : scene);
  return spec ? protocol_parameters(*spec) : ProtocolParameters{};
}

}  // namespace grains::campaign
