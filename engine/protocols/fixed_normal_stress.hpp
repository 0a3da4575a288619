#pragma once
// Fixed normal stress (MODEL.md §6): the shear rate is imposed and the volume follows the
// measured Sigma_yy through an integral feedback, applied to L_y by an affine remap of y (x and
// z fixed; peculiar velocities kept). Because V integrates the error, a stationary V implies
// <Sigma_yy> = Sigma_yy^SP over the controlled steps.
//
// Two laws (scene protocol.controller):
//  - "relative" (default): d ln V / d gamma = g (Sigma_yy - SP) / SP, g = gain_per_strain.
//    The loop's time constant is 1 / (g beta) units of strain, beta = -d ln Sigma_yy / d ln V of
//    the sheared packing (about 8 at I ~ 0.5 up to about 100 near jamming at low I, measured in
//    results/fig1_small), whatever the box size and the shear rate. g = 0.4 is the paper's
//    alpha = 0.1 a^3/tau_I at its box (V ~ 2.6e4 a^3) and its Fig. 2 rate gdot_d = 1e-5, where the
//    paper's law is fast (1/(g beta) ~ 0.03 strain); at higher rates or stresses the paper's
//    absolute alpha is a slower loop (0.7-13 strain at gdot_d = 1e-4..1e-3, Sigma_yy = 1e-2: the
//    4-6% set-point misses of issue 14), this one is not.
//    The controller acts every `control_every` steps (a sampled feedback: the stress of that step,
//    the strain since the last action), at least every 1e-3 strain and every half contact time;
//    the steps between pay neither for the stress nor for the remap. Start-up: the same law on
//    ln(Sigma_yy/SP) with startup_gain_per_strain (symmetric for large errors).
//  - "paper": the paper's law verbatim, each step, V(t+dt) = V(t) + alpha dt (Sigma_yy - SP)/SP,
//    alpha = gain in a^3/tau_I (startup_gain during start-up).
// Each action's |d ln V| is capped (max_relative_volume_step); capped actions are counted and
// reported, since a cap on a skewed error distribution biases the mean.
// The start-up phase ends when the mean relative error of three consecutive blocks (each at
// least kStartupBlockStrain of strain and kStartupBlockActions actions) is below the tolerance,
// or at startup_max_strain; it is reported and excluded from the averages.
#include "protocols/protocol.hpp"
#include "protocols/set_point_statistics.hpp"

namespace grains {

class FixedNormalStress final : public Protocol {
 public:
  enum class Law { Relative, Paper };
  struct Params {
    Law law = Law::Relative;
    double sigma_yy = 1e-3;        // set point
    double shear_rate = 1e-3;
    double gain_per_strain = 0.4;          // relative: g
    double startup_gain_per_strain = 2.0;  // relative: g during start-up
    double gain = 0.1;                     // paper: alpha, volume per unit time
    double startup_gain = 10.0;            // paper: alpha during start-up
    double startup_tolerance = 0.05;
    double startup_max_strain = 2.0;
    long control_every = 1;                // steps per action
    double max_relative_volume_step = 1e-4;  // cap on |dV/V| per action
  };
  static constexpr double kStartupBlockStrain = 0.01;
  static constexpr long kStartupBlockActions = 16;
  static constexpr int kStartupBlocks = 3;
  // The relative law's default interval: every half contact time, at least every 1e-3 strain.
  static constexpr double kMaxStrainPerAction = 1e-3;
  static long default_control_every(double dt, double contact_time, double shear_rate);

  explicit FixedNormalStress(const Params& p) : p_(p) {}
  std::string name() const override { return "fixed_normal_stress"; }
  bool needs_stress_this_step() const override { return acts_this_step(); }
  bool changes_state_this_step() const override { return acts_this_step(); }
  void start(LeesEdwardsBox& box) override;
  void update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) override;
  bool in_startup() const override { return startup_; }
  double startup_end_strain() const override { return startup_end_strain_; }
  void begin_measurement() override;
  nlohmann::json report() const override;
  nlohmann::json state() const override;
  void restore(const nlohmann::json& s) override;

 private:
  bool acts_this_step() const { return steps_since_action_ + 1 >= p_.control_every; }
  // Relative change of the volume for this action (over strain, dt since the last), before the cap.
  double volume_change(double relative_error, double ratio, double strain, double dt, double volume) const;
  // Start-up: adds an action to the current block and ends the phase when the blocks have settled.
  void count_startup_action(double relative_error, double strain);

  Params p_;
  bool startup_ = true;
  double strain_ = 0;
  double startup_end_strain_ = -1;
  bool startup_settled_ = false;
  long steps_since_action_ = 0;
  double strain_since_action_ = 0;
  long block_actions_ = 0;
  double block_sum_ = 0, block_strain_ = 0;
  int good_blocks_ = 0;
  SetPointStatistics held_;
  long capped_actions_ = 0, measured_capped_actions_ = 0, actions_ = 0;
};

}  // namespace grains
