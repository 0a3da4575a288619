#pragma once
// Steady-state statistics of a run's samples: block-averaged means and errors for every
// quantity, as written to summary.json.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "simulation.hpp"
#include "stats/block_average.hpp"

namespace grains {

// The scalar series the summary reports, by name, extracted from samples.
struct SeriesSet {
  std::vector<std::string> names;
  std::vector<std::vector<double>> values;
  const std::vector<double>& get(const std::string& name) const;
};
SeriesSet measured_series(const std::vector<Sample>& samples);

// {"mean", "stderr", "effective_samples", "correlation_strain", "converged"}
nlohmann::json estimate_json(const BlockEstimate& e, double sample_strain);

// All steady-state quantities over the samples (measured window only).
nlohmann::json steady_state_json(const std::vector<Sample>& measured, double sample_strain);

}  // namespace grains
