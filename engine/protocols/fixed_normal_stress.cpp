#include "protocols/fixed_normal_stress.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

long FixedNormalStress::default_control_every(double dt, double contact_time, double shear_rate) {
  const double by_contact = std::floor(0.5 * contact_time / dt);
  const double by_strain = std::floor(kMaxStrainPerAction / (shear_rate * dt));
  return std::max(1L, static_cast<long>(std::min({by_contact, by_strain, 1e6})));
}

void FixedNormalStress::start(LeesEdwardsBox& box) { box.shear_rate = p_.shear_rate; }

double FixedNormalStress::volume_change(double e, double ratio, double strain, double dt, double volume) const {
  if (p_.law == Law::Paper) return (startup_ ? p_.startup_gain : p_.gain) * dt * e / volume;
  if (startup_) {
    // ln(Sigma/SP), bounded to +-ln 10: a start far above or below the set point moves the
    // volume at the same pace either way.
    const double l = std::clamp(std::log(std::max(ratio, 0.1)), -std::log(10.0), std::log(10.0));
    return p_.startup_gain_per_strain * l * strain;
  }
  return p_.gain_per_strain * e * strain;
}

void FixedNormalStress::count_startup_action(double e, double strain) {
  block_sum_ += e;
  block_strain_ += strain;
  if (++block_actions_ >= kStartupBlockActions && block_strain_ >= kStartupBlockStrain) {
    good_blocks_ = std::fabs(block_sum_ / block_actions_) < p_.startup_tolerance ? good_blocks_ + 1 : 0;
    block_actions_ = 0;
    block_sum_ = block_strain_ = 0;
  }
  if (good_blocks_ >= kStartupBlocks || strain_ >= p_.startup_max_strain) {
    startup_settled_ = good_blocks_ >= kStartupBlocks;
    startup_ = false;
    startup_end_strain_ = strain_;
  }
}

void FixedNormalStress::update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) {
  const double dstrain = box.shear_rate * dt;
  strain_ += dstrain;
  strain_since_action_ += dstrain;
  if (!acts_this_step()) {
    ++steps_since_action_;
    return;
  }
  const double steps = static_cast<double>(steps_since_action_ + 1);
  const double strain = strain_since_action_;
  steps_since_action_ = 0;
  strain_since_action_ = 0;
  ++actions_;
  const double ratio = stress->yy() / p_.sigma_yy;
  const double e = ratio - 1.0;
  held_.add(e);
  // The phase test first (the action that ends the start-up already uses the measuring law).
  if (startup_) count_startup_action(e, strain);
  const double v = box.volume();
  double rel = volume_change(e, ratio, strain, steps * dt, v);  // the cap is symmetric in it
  const double cap = p_.max_relative_volume_step;
  if (std::fabs(rel) > cap) {
    rel = std::copysign(cap, rel);
    ++capped_actions_;
    if (held_.measuring()) ++measured_capped_actions_;
  }
  const double ly_new = p_.law == Law::Paper ? (v + rel * v) / (box.lx * box.lz) : box.ly * std::exp(rel);
  const double f = ly_new / box.ly;
  // Affine remap of y; v_x follows the imposed flow so peculiar velocities are unchanged.
  for (Body& b : p.body) {
    const double y_new = b.y * f;
    b.vx += box.shear_rate * (y_new - b.y);
    b.y = std::min(y_new, std::nextafter(ly_new, 0.0));
  }
  box.ly = ly_new;
}

void FixedNormalStress::begin_measurement() { held_.begin(); }

nlohmann::json FixedNormalStress::report() const {
  nlohmann::json r = {{"sigma_yy_set_point", p_.sigma_yy},
                      {"controller", p_.law == Law::Paper ? "paper" : "relative"},
                      {"control_every_steps", p_.control_every},
                      {"startup_end_strain", startup_end_strain_},
                      {"startup_settled", startup_settled_},
                      {"actions", actions_},
                      {"volume_step_capped_actions", capped_actions_},
                      {"volume_step_capped_measured_actions", measured_capped_actions_}};
  if (p_.law == Law::Paper) {
    r["gain"] = p_.gain;
    r["startup_gain"] = p_.startup_gain;
  } else {
    r["gain_per_strain"] = p_.gain_per_strain;
    r["startup_gain_per_strain"] = p_.startup_gain_per_strain;
  }
  held_.report(r);
  return r;
}

nlohmann::json FixedNormalStress::state() const {
  return {{"startup", startup_}, {"strain", strain_}, {"startup_end_strain", startup_end_strain_},
          {"startup_settled", startup_settled_}, {"steps_since_action", steps_since_action_},
          {"strain_since_action", strain_since_action_}, {"block_actions", block_actions_},
          {"block_sum", block_sum_}, {"block_strain", block_strain_}, {"good_blocks", good_blocks_},
          {"held", held_.state()}, {"capped_actions", capped_actions_},
          {"measured_capped_actions", measured_capped_actions_}, {"actions", actions_}};
}

void FixedNormalStress::restore(const nlohmann::json& s) {
  startup_ = s.at("startup");
  strain_ = s.at("strain");
  startup_end_strain_ = s.at("startup_end_strain");
  startup_settled_ = s.at("startup_settled");
  steps_since_action_ = s.at("steps_since_action");
  strain_since_action_ = s.at("strain_since_action");
  block_actions_ = s.at("block_actions");
  block_sum_ = s.at("block_sum");
  block_strain_ = s.at("block_strain");
  good_blocks_ = s.at("good_blocks");
  held_.restore(s.at("held"));
  capped_actions_ = s.at("capped_actions");
  measured_capped_actions_ = s.at("measured_capped_actions");
  actions_ = s.at("actions");
}

}  // namespace grains
