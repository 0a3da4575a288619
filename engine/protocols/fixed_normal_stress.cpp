#include "protocols/fixed_normal_stress.hpp"

#include <algorithm>
#include <cmath>

namespace grains {

void FixedNormalStress::start(LeesEdwardsBox& box) { box.shear_rate = p_.shear_rate; }

void FixedNormalStress::update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) {
  const double e = (stress->yy() - p_.sigma_yy) / p_.sigma_yy;
  strain_ += box.shear_rate * dt;
  if (measuring_) {
    ++measured_steps_;
    sum_e_ += e;
    sum_e2_ += e * e;
  }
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

void FixedNormalStress::begin_measurement() {
  measuring_ = true;
  measured_steps_ = 0;
  sum_e_ = sum_e2_ = 0;
}

nlohmann::json FixedNormalStress::report() const {
  const double n = std::max<long>(1, measured_steps_);
  return {{"sigma_yy_set_point", p_.sigma_yy},
          {"mean_relative_deviation", sum_e_ / n},
          {"rms_relative_deviation", std::sqrt(sum_e2_ / n)},
          {"controlled_steps", measured_steps_},
          {"gain", p_.gain},
          {"startup_gain", p_.startup_gain},
          {"startup_end_strain", startup_end_strain_},
          {"startup_settled", startup_settled_},
          {"volume_step_capped_steps", capped_steps_}};
}

nlohmann::json FixedNormalStress::state() const {
  return {{"startup", startup_}, {"strain", strain_}, {"startup_end_strain", startup_end_strain_},
          {"startup_settled", startup_settled_}, {"block_steps", block_steps_}, {"block_sum", block_sum_},
          {"good_blocks", good_blocks_}, {"measuring", measuring_}, {"measured_steps", measured_steps_},
          {"sum_e", sum_e_}, {"sum_e2", sum_e2_}, {"capped_steps", capped_steps_}};
}

void FixedNormalStress::restore(const nlohmann::json& s) {
  startup_ = s.at("startup");
  strain_ = s.at("strain");
  startup_end_strain_ = s.at("startup_end_strain");
  startup_settled_ = s.at("startup_settled");
  block_steps_ = s.at("block_steps");
  block_sum_ = s.at("block_sum");
  good_blocks_ = s.at("good_blocks");
  measuring_ = s.at("measuring");
  measured_steps_ = s.at("measured_steps");
  sum_e_ = s.at("sum_e");
  sum_e2_ = s.at("sum_e2");
  capped_steps_ = s.at("capped_steps");
}

}  // namespace grains
