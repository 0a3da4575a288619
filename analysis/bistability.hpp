#pragma once
// Bistability (paper Fig. 1f-h): the histogram P(Sigma_xy) of a state point's steady-state time
// series (sampled every 0.01 strain, all realisations pooled in seed order) fitted by one and by
// two Gaussians, the number chosen by an information criterion for correlated samples, and the
// maxima of the chosen fit with their errors: the stationary value(s) of that state point
// (stats/gaussian_mixture.hpp).
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"
#include "analysis/dataset.hpp"
#include "analysis/state_visits.hpp"
#include "stats/gaussian_mixture.hpp"

namespace grains::analysis {

struct BistabilityOptions {
  std::string quantity = "sigma_xy";                 // a time-series column
  std::vector<std::string> protocols = {"fixed_volume"};  // whose state points; empty: all
  PeakOptions peaks;
  int histogram_bins = 0;                            // 0: chosen from the data (make_histogram)
  // Only the state points this accepts (empty: all), chosen before any series is read.
  std::function<bool(const StatePoint&)> include;
  // A sensitivity check on the start-up transient: a realisation flagged one_way_early
  // (state_visits.hpp) loses its samples before its switch, and the state point is fitted again
  // from what is left (BistabilityResult::dropped_start_up says how many went).
  bool drop_start_up = false;
};

// One realisation's part of a state point's pooled series.
struct RealisationSeries {
  std::string job_id;
  std::uint64_t seed = 0;
  std::size_t begin = 0, count = 0;  // its samples in BistabilityResult::series
  double sample_strain = 0.01;       // strain between its samples (run.sample_every_strain)
};

struct RealisationVisits {
  RealisationSeries realisation;
  StateVisits visits;
};

struct BistabilityResult {
  StatePoint point;
  std::string quantity;
  std::vector<double> series;  // pooled measured samples
  std::vector<RealisationSeries> realisations;  // in pooled (seed) order
  PeakAnalysis fit;
  Histogram histogram;
  // Where the two-Gaussian fit has two states (has_two_states): each realisation's visits to
  // them, split by thresholds between the two components (state_visits.hpp); else empty.
  std::optional<VisitThresholds> thresholds;
  std::vector<RealisationVisits> visits;
  // BistabilityOptions::drop_start_up: samples dropped (0: none), from realisations that were
  // one_way_early in the first fit; fit, histogram, series and visits are those of the refit.
  std::size_t dropped_start_up = 0;
};

// Ashman's d = |m2 - m1| / sqrt((s1^2 + s2^2) / 2) of a two-component fit (NaN otherwise):
// > 2 for cleanly separated peaks.
double ashman_d(const MixtureFit& two);
// The two-Gaussian fit describes two states: the chosen fit has two maxima; or, where one
// Gaussian was chosen, its two components are positive, a decade or more apart and cleanly
// separated (Ashman d >= 2): a rare excursion to the other state, too few samples to outweigh the
// criterion's penalty (fixed volume near jamming: unjammed and jammed Sigma_xy are three decades
// apart). A single correlated peak, which the two-Gaussian fit splits into halves with d up to ~3,
// is not two states.
bool has_two_states(const PeakAnalysis& fit);

// The state points whose jobs have no stored series (a store that keeps none, or a pack that
// dropped them) are left out, and listed in without_series when it is given. An error when no
// finished state point is of the protocols, or when none that include accepts has series; empty
// when include accepts none.
std::vector<BistabilityResult> analyse_bistability(campaign::Store& store, const Selection& selection,
                                                   const BistabilityOptions& options,
                                                   std::vector<StatePoint>* without_series = nullptr);
// One state point's pooled series (exposed for tests and plots); realisations: its parts (empty:
// one realisation of every sample, 0.01 strain apart).
BistabilityResult analyse_series(const StatePoint& point, const std::string& quantity, std::vector<double> series,
                                 const BistabilityOptions& options, std::vector<RealisationSeries> realisations = {});

}  // namespace grains::analysis
