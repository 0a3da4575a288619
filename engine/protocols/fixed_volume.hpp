#pragma once
// Fixed volume: phi and the shear rate are imposed; nothing is fed back.
#include "protocols/protocol.hpp"

namespace grains {

class FixedVolume final : public Protocol {
 public:
  explicit FixedVolume(double shear_rate) : shear_rate_(shear_rate) {}
  std::string name() const override { return "fixed_volume"; }
  void start(LeesEdwardsBox& box) override { box.shear_rate = shear_rate_; }
  bool changes_state_this_step() const override { return false; }
  nlohmann::json state() const override { return nlohmann::json::object(); }

 private:
  double shear_rate_;
};

}  // namespace grains
