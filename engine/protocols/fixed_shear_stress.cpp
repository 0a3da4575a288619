#include "protocols/fixed_shear_stress.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

void FixedShearStress::update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) {
  (void)p;
  const double sxy = stress->xy();
  const double e = (p_.sigma_xy - sxy) / p_.sigma_xy;
  time_ += dt;
  held_.add(-e);
  // Arrest test over consecutive windows of fixed duration.
  window_time_ += dt;
  window_strain_ += box.shear_rate * dt;
  window_stress_ += sxy;
  ++window_steps_;
  const double window = p_.arrest_window_strain / p_.initial_shear_rate;
  if (window_time_ >= window) {
    const double mean_rate = window_strain_ / window_time_;
    if (mean_rate < p_.arrest_fraction * p_.initial_shear_rate && !arrested_) {
      arrested_ = true;
      arrest_time_ = time_;
      arrest_mean_rate_ = mean_rate;
      arrest_mean_stress_ = window_stress_ / window_steps_;
    }
    window_time_ = window_strain_ = window_stress_ = 0;
    window_steps_ = 0;
  }
  box.shear_rate = std::max(0.0, box.shear_rate + p_.gain * p_.initial_shear_rate * dt * e);
}

void FixedShearStress::begin_measurement() { held_.begin(); }

nlohmann::json FixedShearStress::report() const {
  nlohmann::json r = {{"sigma_xy_set_point", p_.sigma_xy},
                      {"gain", p_.gain},
                      {"initial_shear_rate", p_.initial_shear_rate},
                      {"arrested", arrested_}};
  held_.report(r);
  if (arrested_) {
    r["arrest_time"] = arrest_time_;
    r["arrest_mean_shear_rate"] = arrest_mean_rate_;
    r["arrest_mean_sigma_xy"] = arrest_mean_stress_;
  }
  return r;
}

nlohmann::json FixedShearStress::state() const {
  return {{"window_time", window_time_}, {"window_strain", window_strain_}, {"window_stress", window_stress_},
          {"window_steps", window_steps_}, {"arrested", arrested_}, {"arrest_time", arrest_time_},
          {"arrest_mean_rate", arrest_mean_rate_}, {"arrest_mean_stress", arrest_mean_stress_},
          {"time", time_}, {"held", held_.state()}};
}

void FixedShearStress::restore(const nlohmann::json& s) {
  window_time_ = s.at("window_time");
  window_strain_ = s.at("window_strain");
  window_stress_ = s.at("window_stress");
  window_steps_ = s.at("window_steps");
  arrested_ = s.at("arrested");
  arrest_time_ = s.at("arrest_time");
  arrest_mean_rate_ = s.at("arrest_mean_rate");
  arrest_mean_stress_ = s.at("arrest_mean_stress");
  time_ = s.at("time");
  held_.restore(s.at("held"));
}

}  // namespace grains
