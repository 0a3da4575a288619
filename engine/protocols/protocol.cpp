#include "protocols/protocol.hpp"

#include "protocols/fixed_normal_stress.hpp"
#include "protocols/fixed_shear_stress.hpp"
#include "protocols/fixed_volume.hpp"

namespace grains {

std::unique_ptr<Protocol> make_protocol(const Scene& scene) {
  const Scene::Protocol& p = scene.protocol;
  switch (p.type) {
    case ProtocolType::FixedVolume:
      return std::make_unique<FixedVolume>(p.shear_rate);
    case ProtocolType::FixedNormalStress: {
      FixedNormalStress::Params q;
      q.sigma_yy = p.sigma_yy;
      q.shear_rate = p.shear_rate;
      q.gain = p.gain;
      q.startup_gain = p.startup_gain;
      q.startup_tolerance = p.startup_tolerance;
      q.startup_max_strain = p.startup_max_strain;
      return std::make_unique<FixedNormalStress>(q);
    }
    case ProtocolType::FixedShearStress: {
      FixedShearStress::Params q;
      q.sigma_xy = p.sigma_xy;
      q.initial_shear_rate = p.shear_rate;
      q.gain = p.gain;
      q.arrest_fraction = p.arrest_fraction;
      q.arrest_window_strain = p.arrest_window_strain;
      return std::make_unique<FixedShearStress>(q);
    }
  }
  return nullptr;
}

}  // namespace grains
