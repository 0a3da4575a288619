#pragma once
// Fixed shear stress (MODEL.md §6, the paper's Fig. 3): the volume is fixed and the shear
// rate follows the analogue of the volume feedback,
//   gdot(t+dt) = max(0, gdot(t) + gain * gdot_0 * dt * (Sigma_xy^SP - Sigma_xy) / Sigma_xy^SP),
// with gdot_0 the initial rate, so gain is a rate (1/tau). Flow arrest — the mean shear rate
// over a window collapsing below arrest_fraction * gdot_0 while the stress misses the set
// point — is detected and reported as the outcome of the run.
#include "protocols/protocol.hpp"
#include "protocols/set_point_statistics.hpp"

namespace grains {

class FixedShearStress final : public Protocol {
 public:
  struct Params {
    double sigma_xy = 5e-5;
    double initial_shear_rate = 1e-4;
    double gain = 1e-3;
    double arrest_fraction = 0.01;
    double arrest_window_strain = 0.2;  // window length in units of strain at the initial rate
  };
  explicit FixedShearStress(const Params& p) : p_(p) {}
  std::string name() const override { return "fixed_shear_stress"; }
  bool needs_stress_this_step() const override { return true; }
  void start(LeesEdwardsBox& box) override { box.shear_rate = p_.initial_shear_rate; }
  void update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) override;
  bool arrested() const override { return arrested_; }
  void begin_measurement() override;
  nlohmann::json report() const override;
  nlohmann::json state() const override;
  void restore(const nlohmann::json& s) override;

 private:
  Params p_;
  double window_time_ = 0, window_strain_ = 0, window_stress_ = 0;
  long window_steps_ = 0;
  bool arrested_ = false;
  double arrest_time_ = -1, arrest_mean_rate_ = 0, arrest_mean_stress_ = 0;
  double time_ = 0;
  SetPointStatistics held_;
};

}  // namespace grains
