// The two-state segmentation of a bistable realisation (analysis/state_visits.hpp): thresholds
// between the two components, switches and dwell strains of series with known switch times,
// hysteresis against noise that crosses the midpoint, the one-way start-up flag, and the
// per-realisation visits of a pooled state point.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "analysis/bistability.hpp"
#include "analysis/state_visits.hpp"
#include "core/random.hpp"

using namespace grains;
using namespace grains::analysis;

namespace {

// Sigma_xy-like levels three decades apart, with multiplicative noise of at most a factor 2 either
// way: never past the thresholds (8.5e-6 and 6.6e-5 for these levels).
constexpr double kLow = 1.1e-6, kHigh = 5.1e-4;

// Stretches of given lengths (samples), alternating from `high_first`.
std::vector<double> stretches(const std::vector<int>& lengths, bool high_first, std::uint64_t seed) {
  Random rng(seed);
  std::vector<double> x;
  bool high = high_first;
  for (int n : lengths) {
    for (int i = 0; i < n; ++i) x.push_back((high ? kHigh : kLow) * std::exp2(2 * rng.uniform() - 1));
    high = !high;
  }
  return x;
}

// A fixed-volume state point of two realisations pooled in seed order (1000 samples each, 0.01
// strain apart): seed 1 switches 6 times; seed 2 opens unjammed for `early` samples, then stays
// jammed.
struct Pooled {
  StatePoint point;
  std::vector<double> series, seed_two;
  std::vector<RealisationSeries> parts;
};
Pooled switching_and_one_way(int early, std::uint64_t rng_seed) {
  Pooled p;
  p.point.state_point_id = "sp";
  p.point.protocol = "fixed_volume";
  p.point.job_ids = {"job-one", "job-two"};
  p.series = stretches({300, 150, 100, 150, 100, 100, 100}, true, rng_seed);
  p.seed_two = stretches({early, 1000 - early}, false, rng_seed + 1);
  p.parts = {{"job-one", 1, 0, p.series.size(), 0.01}, {"job-two", 2, p.series.size(), p.seed_two.size(), 0.01}};
  p.series.insert(p.series.end(), p.seed_two.begin(), p.seed_two.end());
  return p;
}

}  // namespace

TEST(StateVisits, ThresholdsSitAtThirdsOnALogAxisForStatesDecadesApart) {
  const VisitThresholds t = visit_thresholds(kHigh, kLow);  // either order
  EXPECT_TRUE(t.log_axis);
  EXPECT_NEAR(std::log(t.lower), std::log(kLow) + std::log(kHigh / kLow) / 3, 1e-12);
  EXPECT_NEAR(std::log(t.upper), std::log(kLow) + 2 * std::log(kHigh / kLow) / 3, 1e-12);
  EXPECT_NEAR(t.lower, 8.5e-6, 0.1e-6);
  EXPECT_NEAR(t.upper, 6.6e-5, 0.1e-5);
  // Less than a decade apart, or a component <= 0: linear thirds.
  const VisitThresholds l = visit_thresholds(1.0, 3.0);
  EXPECT_FALSE(l.log_axis);
  EXPECT_DOUBLE_EQ(l.lower, 5.0 / 3);
  EXPECT_DOUBLE_EQ(l.upper, 7.0 / 3);
  const VisitThresholds n = visit_thresholds(-1e-6, 5e-4);
  EXPECT_FALSE(n.log_axis);
  EXPECT_THROW(visit_thresholds(1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(visit_thresholds(NAN, 1.0), std::invalid_argument);
}

TEST(StateVisits, SwitchesAndDwellsOfKnownStretches) {
  // high 120, low 30, high 400, low 220, high 230 samples (1000 at 0.01 strain: 10 strain).
  const std::vector<double> x = stretches({120, 30, 400, 220, 230}, true, 3);
  const StateVisits v = segment_states(x, visit_thresholds(kLow, kHigh), 0.01);
  EXPECT_EQ(v.samples, 1000u);
  EXPECT_TRUE(v.starts_high);
  EXPECT_EQ(v.switches, 4);
  EXPECT_EQ(v.high_visits, 3);
  EXPECT_EQ(v.low_visits, 2);
  EXPECT_NEAR(v.first_switch, 1.20, 1e-12);
  EXPECT_NEAR(v.longest_high, 4.00, 1e-12);
  EXPECT_NEAR(v.longest_low, 2.20, 1e-12);
  EXPECT_NEAR(v.low_fraction, 0.25, 1e-12);
  EXPECT_FALSE(v.one_way_early);
  // The strain between samples scales every strain.
  const StateVisits w = segment_states(x, visit_thresholds(kLow, kHigh), 0.02);
  EXPECT_NEAR(w.longest_high, 8.00, 1e-12);
  EXPECT_EQ(w.switches, 4);
}

TEST(StateVisits, NoiseAcrossTheMidpointIsNotASwitch) {
  // A jammed run whose dips reach below the (log) midpoint, 2.4e-5, but not below the lower
  // threshold: one visit, no switch. A midpoint rule would count 2 switches per dip.
  std::vector<double> x = stretches({500}, true, 5);
  for (std::size_t i = 50; i < x.size(); i += 100) x[i] = 1.2e-5;
  const VisitThresholds t = visit_thresholds(kLow, kHigh);
  ASSERT_LT(x[50], std::sqrt(t.lower * t.upper));
  ASSERT_GT(x[50], t.lower);
  const StateVisits v = segment_states(x, t, 0.01);
  EXPECT_EQ(v.switches, 0);
  EXPECT_EQ(v.high_visits, 1);
  EXPECT_EQ(v.low_visits, 0);
  EXPECT_LT(v.first_switch, 0);
  EXPECT_DOUBLE_EQ(v.low_fraction, 0);
  // One sample past the threshold is a switch (and the next high sample one back).
  x[250] = 5e-6;
  const StateVisits d = segment_states(x, t, 0.01);
  EXPECT_EQ(d.switches, 2);
  EXPECT_EQ(d.low_visits, 1);
  EXPECT_NEAR(d.longest_low, 0.01, 1e-12);
}

TEST(StateVisits, ASampleAtOrBelowZeroIsLowOnALogAxis) {
  std::vector<double> x = stretches({100, 100}, true, 7);
  x[150] = -3e-6;  // an unjammed sample can be negative
  x[160] = 0;
  const StateVisits v = segment_states(x, visit_thresholds(kLow, kHigh), 0.01);
  EXPECT_EQ(v.switches, 1);
  EXPECT_NEAR(v.low_fraction, 0.5, 1e-12);
  // A series that opens at zero opens low.
  x[0] = 0;
  EXPECT_FALSE(segment_states(x, visit_thresholds(kLow, kHigh), 0.01).starts_high);
}

TEST(StateVisits, OneEarlySwitchWithoutReturnIsFlaggedAsTheStartUpTransient) {
  const VisitThresholds t = visit_thresholds(kLow, kHigh);
  // Seed 2 of phi = 0.596 at 1e-5 in the Fig. 1 campaign: unjammed for its first half strain of
  // ten, jammed after.
  const StateVisits early = segment_states(stretches({50, 950}, false, 9), t, 0.01);
  EXPECT_EQ(early.switches, 1);
  EXPECT_FALSE(early.starts_high);
  EXPECT_TRUE(early.one_way_early);
  EXPECT_NEAR(early.low_fraction, 0.05, 1e-12);
  // A single switch late in the window is a long visit, not the transient.
  EXPECT_FALSE(segment_states(stretches({500, 500}, false, 9), t, 0.01).one_way_early);
  // An early switch that comes back is switching.
  EXPECT_FALSE(segment_states(stretches({50, 30, 920}, false, 9), t, 0.01).one_way_early);
  // Exactly at 10 % is not "in the first 10 %".
  EXPECT_FALSE(segment_states(stretches({100, 900}, false, 9), t, 0.01).one_way_early);
  EXPECT_TRUE(segment_states(stretches({99, 901}, false, 9), t, 0.01).one_way_early);
}

TEST(StateVisits, RefusesAnEmptySeriesOrANonPositiveSampleStrain) {
  const VisitThresholds t = visit_thresholds(kLow, kHigh);
  EXPECT_THROW(segment_states({}, t, 0.01), std::invalid_argument);
  EXPECT_THROW(segment_states({1e-6}, t, 0), std::invalid_argument);
}

TEST(StateVisits, EachRealisationOfAPooledBistablePointIsSegmentedAndAUnimodalOneIsNot) {
  // Seed 2 jams 40 samples in, for good.
  const Pooled pooled = switching_and_one_way(40, 11);
  const StatePoint& p = pooled.point;
  BistabilityOptions o;
  o.peaks.bootstrap = 20;
  const BistabilityResult r = analyse_series(p, "sigma_xy", pooled.series, o, pooled.parts);
  ASSERT_TRUE(has_two_states(r.fit));
  ASSERT_TRUE(r.thresholds.has_value());
  ASSERT_EQ(r.visits.size(), 2u);
  EXPECT_EQ(r.visits[0].realisation.seed, 1u);
  EXPECT_EQ(r.visits[0].visits.switches, 6);
  EXPECT_FALSE(r.visits[0].visits.one_way_early);
  EXPECT_EQ(r.visits[1].realisation.job_id, "job-two");
  EXPECT_EQ(r.visits[1].visits.switches, 1);
  EXPECT_TRUE(r.visits[1].visits.one_way_early);
  EXPECT_NEAR(r.visits[1].visits.first_switch, 0.40, 1e-12);

  // One state with Gaussian noise: no second state, no visits.
  Random rng(13);
  std::vector<double> g(2000);
  for (double& v : g) {
    double u = rng.uniform();
    while (u <= 0) u = rng.uniform();
    v = 5e-4 + 1e-4 * std::sqrt(-2 * std::log(u)) * std::cos(6.283185307179586 * rng.uniform());
  }
  const BistabilityResult u = analyse_series(p, "sigma_xy", g, o);
  EXPECT_FALSE(has_two_states(u.fit));
  EXPECT_TRUE(u.visits.empty());
}

TEST(StateVisits, ARareExcursionDecadesAwayIsTwoStatesAndASplitSinglePeakIsNot) {
  auto fit = [](double m1, double s1, double m2, double s2, int chosen) {
    PeakAnalysis f;
    f.two.components = {{0.95, m1, s1}, {0.05, m2, s2}};
    f.chosen_components = chosen;
    if (chosen == 2) f.peaks = {m1, m2};
    else f.peaks = {m1};
    return f;
  };
  // A jammed run's one correlated peak, split by the two-Gaussian fit into halves: d = 2.5, but
  // the components are 20 % apart.
  const PeakAnalysis split = fit(1.30e-3, 1e-4, 1.55e-3, 1e-4, 1);
  ASSERT_GT(ashman_d(split.two), 2);
  EXPECT_FALSE(has_two_states(split));
  // 0.597 at 1e-5: one Gaussian chosen, but a 0.5-strain visit to the unjammed state, three
  // decades down.
  EXPECT_TRUE(has_two_states(fit(7e-4, 1.5e-4, 1e-6, 5e-7, 1)));
  // Decades apart but overlapping (d < 2): not clean enough.
  EXPECT_FALSE(has_two_states(fit(1e-4, 1e-3, 1e-6, 1e-3, 1)));
  // Two maxima chosen: two states at any separation.
  EXPECT_TRUE(has_two_states(fit(1.30e-3, 1e-4, 1.55e-3, 1e-4, 2)));
}

TEST(StateVisits, DropStartUpRefitsWithoutTheSamplesBeforeAOneWaySwitch) {
  // Seed 2 opens unjammed for 60 samples, then stays jammed.
  const Pooled pooled = switching_and_one_way(60, 21);
  const std::vector<double>& a = pooled.series;
  const std::vector<double>& b = pooled.seed_two;
  BistabilityOptions o;
  o.peaks.bootstrap = 20;
  const BistabilityResult kept = analyse_series(pooled.point, "sigma_xy", a, o, pooled.parts);
  EXPECT_EQ(kept.dropped_start_up, 0u);
  EXPECT_EQ(kept.series.size(), 2000u);
  o.drop_start_up = true;
  const BistabilityResult r = analyse_series(pooled.point, "sigma_xy", a, o, pooled.parts);
  EXPECT_EQ(r.dropped_start_up, 60u);
  ASSERT_EQ(r.series.size(), 1940u);
  // Seed 2 now opens jammed: its first sample is the first after the switch.
  EXPECT_DOUBLE_EQ(r.series[1000], b[60]);
  ASSERT_EQ(r.realisations.size(), 2u);
  EXPECT_EQ(r.realisations[1].begin, 1000u);
  EXPECT_EQ(r.realisations[1].count, 940u);
  ASSERT_EQ(r.visits.size(), 2u);
  EXPECT_EQ(r.visits[0].visits.switches, 6);  // seed 1 untouched
  EXPECT_EQ(r.visits[1].visits.switches, 0);
  EXPECT_TRUE(r.visits[1].visits.starts_high);
  // The weight of the high component grows by what was dropped from the low state.
  ASSERT_TRUE(kept.fit.bistable() && r.fit.bistable());
  EXPECT_GT(r.fit.two.components[1].weight, kept.fit.two.components[1].weight);
}
