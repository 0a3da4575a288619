#include "protocols/fixed_normal_stress.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

void FixedNormalStress::start(LeesEdwardsBox& box) { box.shear_rate = p_.shear_rate; }

void FixedNormalStress::update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) {
  const double e = (stress->yy() - p_.sigma_yy) / p_.sigma_yy;
  strain_ += box.shear_rate * dt;
  held_.add(e);
  if (startup_) {
    block_sum_ += e;
    if (++block_steps_ == kStartupBlockSteps) {
      good_blocks_ = std::fabs(block_sum_ / block_steps_) < p_.startup_tolerance ? good_blocks_ + 1 : 0;
      block_steps_ = 0;
      block_sum_ = 0;
    }
    if (good_blocks_ >= kStartupBlocks || strain_ >= p_.startup_max_strain) {
      startup_settled_ = good_blocks_ >= kStartupBlocks;
      startup_ = false;
      startup_end_strain_ = strain_;
    }
  }
  const double alpha = startup_ ? p_.startup_gain : p_.gain;
  const double v = box.volume();
  double dv = alpha * dt * e;
  const double cap = p_.max_relative_volume_step * v;
  if (std::fabs(dv) > cap) {
    dv = std::copysign(cap, dv);
    ++capped_steps_;
  }
  const double ly_new = (v + dv) / (box.lx * box.lz);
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
          {"gain", p_.gain},
          {"startup_gain", p_.startup_gain},
          {"startup_end_strain", startup_end_strain_},
          {"startup_settled", startup_settled_},
          {"volume_step_capped_steps", capped_steps_}};
  held_.report(r);
  return r;
}

nlohmann::json FixedNormalStress::state() const {
  return {{"startup", startup_}, {"strain", strain_}, {"startup_end_strain", startup_end_strain_},
          {"startup_settled", startup_settled_}, {"block_steps", block_steps_}, {"block_sum", block_sum_},
          {"good_blocks", good_blocks_}, {"held", held_.state()}, {"capped_steps", capped_steps_}};
}

void FixedNormalStress::restore(const nlohmann::json& s) {
  startup_ = s.at("startup");
  strain_ = s.at("strain");
  startup_end_strain_ = s.at("startup_end_strain");
  startup_settled_ = s.at("startup_settled");
  block_steps_ = s.at("block_steps");
  block_sum_ = s.at("block_sum");
  good_blocks_ = s.at("good_blocks");
  held_.restore(s.at("held"));
  capped_steps_ = s.at("capped_steps");
}

}  // namespace grains
