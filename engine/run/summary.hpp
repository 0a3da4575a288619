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

// The measured samples of a run's timeseries.csv (the rows with measured = 1), to the file's
// 10 significant digits: what measured_series reads. The file has the pair stress's diagonal,
// xy, xz and yz (the transposed entries are set equal to them), the lubrication part's xy and yy
// (wet: contact = pair - lubrication for those two; the other components are all in contact),
// the kinetic stress's diagonal and xy, phi, contact numbers, energies, L_y, the shear rate and
// CPU seconds. Not in the file, so zero: max_overlap_ratio. InputError names the file and the row
// for a missing column, a short row or a value that is not a number.
std::vector<Sample> read_measured_samples(const std::string& timeseries_csv);

// A summary written with an older drift test, tested again with this version's (calibrated:
// stats/trend.hpp) on the run's measured samples. The samples must be the run's: their count
// and every quantity's mean must agree with the stored ones (to 1e-6 of |mean| + stderr: the
// file's rounding), else InputError says which differs. Only each quantity's "trend" and the
// "drifting" list change; "drift_retest" records the code version and the previous list.
struct DriftRetest {
  nlohmann::json summary;
  std::vector<std::string> before, after;  // the drifting lists
};
DriftRetest retest_drift(const nlohmann::json& summary, const std::vector<Sample>& measured);

// True when every quantity's trend in the summary carries the calibrated test's p_value (or it
// has no trends: nothing to retest).
bool has_calibrated_drift_test(const nlohmann::json& summary);

}  // namespace grains
