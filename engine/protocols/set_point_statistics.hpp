#pragma once
// How well a controller held its set point over the measured window: the mean and rms of the
// relative deviation (stress / set point - 1) over every controlled step.
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

namespace grains {

class SetPointStatistics {
 public:
  void begin() {
    measuring_ = true;
    steps_ = 0;
    sum_ = sum2_ = 0;
  }
  void add(double relative_deviation) {
    if (!measuring_) return;
    ++steps_;
    sum_ += relative_deviation;
    sum2_ += relative_deviation * relative_deviation;
  }
  bool measuring() const { return measuring_; }
  // Adds mean_relative_deviation, rms_relative_deviation and controlled_steps to r.
  void report(nlohmann::json& r) const {
    const double n = static_cast<double>(std::max<long>(1, steps_));
    r["mean_relative_deviation"] = sum_ / n;
    r["rms_relative_deviation"] = std::sqrt(sum2_ / n);
    r["controlled_steps"] = steps_;
  }
  nlohmann::json state() const { return {{"measuring", measuring_}, {"steps", steps_}, {"sum", sum_}, {"sum2", sum2_}}; }
  void restore(const nlohmann::json& s) {
    measuring_ = s.at("measuring");
    steps_ = s.at("steps");
    sum_ = s.at("sum");
    sum2_ = s.at("sum2");
  }

 private:
  bool measuring_ = false;
  long steps_ = 0;
  double sum_ = 0, sum2_ = 0;
};

}  // namespace grains
