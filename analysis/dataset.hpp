#pragma once
// What the analysis reads from a campaign store (docs/campaign.md): the ensemble-averaged
// state points of the finished jobs (imposed values from each state point's scene, results
// from the results table), a job's sampled time series and its banding profiles.
//
// Ensemble errors: campaign::ensemble_stat, the rule `grains query --ensemble` uses too (by
// default the larger of the standard error across realisations and the within-run errors
// propagated; Selection::error_rule).
//
// All problems (no such file, no finished jobs, a campaign the store does not hold, no time
// series kept, a column the time series lacks) throw InputError naming what is missing.
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"
#include "campaign/ensemble.hpp"
#include "campaign/store.hpp"

namespace grains::analysis {

struct Selection {
  std::optional<std::string> campaign;  // only this campaign's jobs
  bool keep_unheld = false;             // keep jobs that did not hold their protocol (protocol_checks)
  campaign::EnsembleError error_rule = campaign::EnsembleError::Larger;
};

// Whether a finished job held its protocol (issue 15): a fixed-Sigma_yy job (fixed-Sigma_xy: its
// Sigma_xy) whose mean is off its set point by more than 1 % AND by more than two of its
// standard errors, or that still drifts in a quantity of the curves (phi, mu, I, Sigma_yy,
// Sigma_xy, shear rate), did not. Such jobs are left out of the state points (and so of every
// curve, slope and window) unless Selection::keep_unheld; `grains analyse` lists them with the
// reason. Fixed-volume jobs have nothing to hold and are not listed.
struct ProtocolCheck {
  std::string job_id, state_point_id, protocol, quantity;  // quantity: the one held (sigma_yy, sigma_xy)
  std::uint64_t seed = 0;
  double set_point = NAN, mean = NAN, stderr_ = NAN;
  double shear_rate = NAN;  // the imposed rate (fixed Sigma_yy); NaN where the rate is free (fixed Sigma_xy)
  std::vector<std::string> drifting;  // of the curve quantities
  bool held = true;
  std::string reason;  // why not held
};
inline constexpr double kSetPointTolerance = 0.01;  // relative
inline constexpr double kSetPointSigmas = 2.0;
std::vector<ProtocolCheck> protocol_checks(campaign::Store& store, const Selection& selection);

// Opens an existing store read-only (InputError when it is missing or not a grains store).
campaign::Store open_store(const std::string& path);

// The finished state points. Throws when there are none, or when they mix materials (scenes
// that differ in more than protocol, run and observables): the analysis compares like with like.
std::vector<StatePoint> load_state_points(campaign::Store& store, const Selection& selection);

// One column of a job's stored time series (measured rows only by default), in sampling order.
// A job's series as stored: empty when the store kept none for it (its store.timeseries policy,
// or a pack that dropped them); InputError when the store has no such column at all.
std::vector<double> stored_job_series(campaign::Store& store, const std::string& job_id, const std::string& column,
                                      bool measured_only = true);
std::vector<double> job_series(campaign::Store& store, const std::string& job_id, const std::string& column,
                               bool measured_only = true);
double job_sample_strain(campaign::Store& store, const std::string& job_id);  // run.sample_every_strain

// A job's profiles along one axis: rows are samples, columns slabs.
struct ProfileSeries {
  std::string job_id, axis;
  int bins = 0;
  std::vector<double> strain;      // per sample
  std::vector<int> measured;       // per sample
  std::vector<double> position;    // per sample x bin (L_y changes under fixed normal stress)
  std::vector<double> values;      // per sample x bin: the requested column (NaN: empty slab)
  std::size_t samples() const { return strain.size(); }
};
// column: shear_rate, inertial_number, sigma_xy, sigma_yy, phi, velocity_x, count.
ProfileSeries load_profiles(campaign::Store& store, const std::string& job_id, const std::string& axis,
                            const std::string& column);
// (job id, axis) of every finished job with stored profiles.
std::vector<std::pair<std::string, std::string>> jobs_with_profiles(campaign::Store& store, const Selection& selection);

// Resolves a job id prefix to the full id (InputError if none or ambiguous).
std::string resolve_job(campaign::Store& store, const std::string& prefix);

}  // namespace grains::analysis
