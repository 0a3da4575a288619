#pragma once
// Bistability (paper Fig. 1f-h): the histogram P(Sigma_xy) of a state point's steady-state time
// series (sampled every 0.01 strain, all realisations pooled in seed order) fitted by one and by
// two Gaussians, the number chosen by an information criterion for correlated samples, and the
// maxima of the chosen fit with their errors: the stationary value(s) of that state point
// (stats/gaussian_mixture.hpp).
#include <functional>
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"
#include "analysis/dataset.hpp"
#include "stats/gaussian_mixture.hpp"

namespace grains::analysis {

struct BistabilityOptions {
  std::string quantity = "sigma_xy";                 // a time-series column
  std::vector<std::string> protocols = {"fixed_volume"};  // whose state points; empty: all
  PeakOptions peaks;
  int histogram_bins = 0;                            // 0: chosen from the data (make_histogram)
  // Only the state points this accepts (empty: all), chosen before any series is read.
  std::function<bool(const StatePoint&)> include;
};

struct BistabilityResult {
  StatePoint point;
  std::string quantity;
  std::vector<double> series;  // pooled measured samples
  PeakAnalysis fit;
  Histogram histogram;
};

// The state points whose jobs have no stored series (a store that keeps none, or a pack that
// dropped them) are left out, and listed in without_series when it is given. An error when no
// finished state point is of the protocols, or when none that include accepts has series; empty
// when include accepts none.
std::vector<BistabilityResult> analyse_bistability(campaign::Store& store, const Selection& selection,
                                                   const BistabilityOptions& options,
                                                   std::vector<StatePoint>* without_series = nullptr);
// One state point's pooled series (exposed for tests and plots).
BistabilityResult analyse_series(const StatePoint& point, const std::string& quantity, std::vector<double> series,
                                 const BistabilityOptions& options);

}  // namespace grains::analysis
