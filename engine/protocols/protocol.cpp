#include "protocols/protocol.hpp"

#include "protocols/fixed_normal_stress.hpp"
#include "protocols/fixed_shear_stress.hpp"
#include "protocols/fixed_volume.hpp"

#include "core/overloaded.hpp"

namespace grains {

std::unique_ptr<Protocol> make_protocol(const Scene& scene) {
  const auto fixed_volume = [](const FixedVolumeSpec& p) -> std::unique_ptr<Protocol> {
    return std::make_unique<FixedVolume>(p.shear_rate);
  };
  const auto fixed_normal_stress = [&scene](const FixedNormalStressSpec& p) -> std::unique_ptr<Protocol> {
    FixedNormalStress::Params q;
    q.sigma_yy = p.sigma_yy;
    q.shear_rate = p.shear_rate;
    q.startup_tolerance = p.startup_tolerance;
    q.startup_max_strain = p.startup_max_strain;
    if (p.paper()) {
      q.law = FixedNormalStress::Law::Paper;
      q.gain = p.gain;
      q.startup_gain = p.startup_gain;
      q.control_every = 1;
      q.max_relative_volume_step = 1e-4;
    } else {
      q.law = FixedNormalStress::Law::Relative;
      q.gain_per_strain = p.gain_per_strain;
      q.startup_gain_per_strain = p.startup_gain_per_strain;
      q.control_every = p.control_every_steps > 0
                            ? p.control_every_steps
                            : FixedNormalStress::default_control_every(
                                  scene.run.dt, contact_time_step_limits(scene).contact_time, p.shear_rate);
      q.max_relative_volume_step = 2e-3;
    }
    return std::make_unique<FixedNormalStress>(q);
  };
  const auto fixed_shear_stress = [](const FixedShearStressSpec& p) -> std::unique_ptr<Protocol> {
    FixedShearStress::Params q;
    q.sigma_xy = p.sigma_xy;
    q.initial_shear_rate = p.initial_shear_rate;
    q.gain = p.gain;
    q.arrest_fraction = p.arrest_fraction;
    q.arrest_window_strain = p.arrest_window_strain;
    return std::make_unique<FixedShearStress>(q);
  };
  return std::visit(Overloaded{fixed_volume, fixed_normal_stress, fixed_shear_stress}, scene.protocol.params());
}

}  // namespace grains
