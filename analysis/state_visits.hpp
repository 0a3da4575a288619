#pragma once
// The visits of one realisation to the two states of a bistable state point (paper Fig. 1f:
// how often a run switches, how long it stays, and whether its window opens in a state it then
// leaves for good). The measured series is split into low and high stretches by a two-threshold
// (hysteresis) rule between the two components of the state point's pooled two-Gaussian fit, so
// that noise inside one state does not count as switching: a stretch in the low state ends when a
// sample rises above the upper threshold, one in the high state when a sample falls below the
// lower one. The thresholds lie one and two thirds of the way from the low component to the high
// one, on a log axis when both components are positive and a decade or more apart (Sigma_xy of
// the jammed and unjammed states at fixed volume: three decades), on a linear one otherwise.
#include <cstddef>
#include <string>
#include <vector>

namespace grains::analysis {

// Both positive and the larger at least ten times the smaller: states that a log axis separates.
inline bool decades_apart(double lo, double hi) { return lo > 0 && hi >= 10 * lo; }

struct VisitThresholds {
  double lower = 0, upper = 0;  // the high state ends below `lower`, the low state above `upper`
  bool log_axis = false;
};
// From the means of the two components (either order). std::invalid_argument when they are equal
// or not finite.
VisitThresholds visit_thresholds(double component_a, double component_b);

struct StateVisits {
  std::size_t samples = 0;
  bool starts_high = false;     // the state of the first sample (the side of the midpoint it is on)
  int switches = 0;
  int low_visits = 0, high_visits = 0;        // stretches, the first and last cut by the window
  double low_fraction = 0;                    // of the samples, in low stretches
  double longest_low = 0, longest_high = 0;   // strain of the longest stretch of each (0: none)
  double first_switch = -1;                   // strain into the window of the first switch; < 0: none
  // One switch, in the first 10 % of the window, and no return: the window likely opens inside
  // the start-up transient (a fixed-volume run starts from an unjammed packing), and the samples
  // before the switch bias the time spent in each state.
  bool one_way_early = false;
};
inline constexpr double kOneWayEarlyFraction = 0.1;

// x: one realisation's measured series in sampling order; sample_strain: strain between samples.
// On a log axis a sample <= 0 is below both thresholds. std::invalid_argument for an empty series
// or sample_strain <= 0.
StateVisits segment_states(const std::vector<double>& x, const VisitThresholds& t, double sample_strain);

}  // namespace grains::analysis
