#pragma once
// Fixed normal stress (MODEL.md §6): the shear rate is imposed and the volume follows the
// paper's feedback V(t+dt) = V(t) + alpha dt (Sigma_yy - Sigma_yy^SP) / Sigma_yy^SP, applied
// to L_y by an affine remap of y (x and z fixed; peculiar velocities kept). Because V
// integrates the error, a stationary V implies <Sigma_yy> = Sigma_yy^SP exactly.
// A start far from the set point settles faster with a start-up gain; the start-up phase
// ends when the block-mean relative error stays below a tolerance, is reported, and is
// excluded from the averages.
#include "protocols/protocol.hpp"
#include "protocols/set_point_statistics.hpp"

namespace grains {

class FixedNormalStress final : public Protocol {
 public:
  struct Params {
    double sigma_yy = 1e-3;        // set point
    double shear_rate = 1e-3;
    double gain = 0.1;             // alpha, volume per unit time
    double startup_gain = 10.0;    // alpha during start-up
    double startup_tolerance = 0.05;
    double startup_max_strain = 2.0;
    double max_relative_volume_step = 1e-4;  // safety cap on |dV/V| per step
  };
  // Steps per block of the start-up test, and blocks that must pass in a row.
  static constexpr long kStartupBlockSteps = 5000;
  static constexpr int kStartupBlocks = 3;

  explicit FixedNormalStress(const Params& p) : p_(p) {}
  std::string name() const override { return "fixed_normal_stress"; }
  bool needs_stress_every_step() const override { return true; }
  void start(LeesEdwardsBox& box) override;
  void update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) override;
  bool in_startup() const override { return startup_; }
  double startup_end_strain() const override { return startup_end_strain_; }
  void begin_measurement() override;
  nlohmann::json report() const override;
  nlohmann::json state() const override;
  void restore(const nlohmann::json& s) override;

 private:
  Params p_;
  bool startup_ = true;
  double strain_ = 0;
  double startup_end_strain_ = -1;
  bool startup_settled_ = false;
  long block_steps_ = 0;
  double block_sum_ = 0;
  int good_blocks_ = 0;
  SetPointStatistics held_;
  long capped_steps_ = 0;
};

}  // namespace grains
