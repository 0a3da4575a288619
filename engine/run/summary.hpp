#pragma once
// Steady-state statistics of a run's samples, as written to summary.json: block-averaged
// mean, standard error, effective samples and correlation strain for every quantity, a drift
// test, and how the error fell with measured strain and CPU seconds.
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
// wet: add the contact and lubrication parts of the pair stress as series of their own.
SeriesSet measured_series(const std::vector<Sample>& samples, bool wet = false);

// Any reported quantity, including the derived mu = <Sxy>/<Syy>, I = <gdot>/sqrt(<Syy>) and
// (wet, viscosity eta) J = eta <gdot>/<Syy>.
BlockEstimate estimate(const SeriesSet& s, const std::string& name, double viscosity = 0);
BlockEstimate estimate(const std::vector<Sample>& samples, const std::string& name);

// {"mean", "stderr", "effective_samples", "correlation_strain", "converged"}
nlohmann::json estimate_json(const BlockEstimate& e, double sample_strain);

// All steady-state quantities over the measured samples. viscosity > 0: a wet scene (adds
// the lubrication part of the stress, J, the viscous shear rate and the Stokes number).
nlohmann::json steady_state_json(const std::vector<Sample>& measured, double sample_strain, double viscosity = 0);

}  // namespace grains
