#include "analysis/state_visits.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace grains::analysis {

VisitThresholds visit_thresholds(double a, double b) {
  if (!std::isfinite(a) || !std::isfinite(b) || a == b)
    throw std::invalid_argument("the two states' components must be finite and distinct");
  const double lo = std::min(a, b), hi = std::max(a, b);
  VisitThresholds t;
  t.log_axis = decades_apart(lo, hi);
  if (t.log_axis) {
    const double l = std::log(lo), h = std::log(hi);
    t.lower = std::exp(l + (h - l) / 3);
    t.upper = std::exp(l + 2 * (h - l) / 3);
  } else {
    t.lower = lo + (hi - lo) / 3;
    t.upper = lo + 2 * (hi - lo) / 3;
  }
  return t;
}

StateVisits segment_states(const std::vector<double>& x, const VisitThresholds& t, double sample_strain) {
  if (x.empty()) throw std::invalid_argument("an empty series has no state visits");
  if (!(sample_strain > 0)) throw std::invalid_argument("the strain between samples must be > 0");
  StateVisits v;
  v.samples = x.size();
  const double mid = t.log_axis ? std::sqrt(t.lower * t.upper) : 0.5 * (t.lower + t.upper);
  bool high = x.front() > mid;
  v.starts_high = high;
  std::size_t run = 0, low_samples = 0, switch_at = 0;
  auto close_stretch = [&](bool was_high) {
    const double strain = static_cast<double>(run) * sample_strain;
    if (was_high) {
      ++v.high_visits;
      v.longest_high = std::max(v.longest_high, strain);
    } else {
      ++v.low_visits;
      v.longest_low = std::max(v.longest_low, strain);
    }
  };
  for (std::size_t i = 0; i < x.size(); ++i) {
    const bool flip = high ? x[i] < t.lower : x[i] > t.upper;  // (a NaN ends no stretch)
    if (flip) {
      close_stretch(high);
      high = !high;
      run = 0;
      if (v.switches++ == 0) v.first_switch = static_cast<double>(i) * sample_strain;
      switch_at = i;
    }
    ++run;
    if (!high) ++low_samples;
  }
  close_stretch(high);
  v.low_fraction = static_cast<double>(low_samples) / static_cast<double>(x.size());
  v.one_way_early = v.switches == 1 && static_cast<double>(switch_at) < kOneWayEarlyFraction * static_cast<double>(x.size());
  return v;
}

}  // namespace grains::analysis
