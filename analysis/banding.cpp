#include "analysis/banding.hpp"

#include <cmath>

#include "core/error.hpp"
#include "observables/profiles.hpp"

namespace grains::analysis {

std::vector<BandingResult> analyse_banding(campaign::Store& store, const Selection& sel, const std::string& prefix) {
  const std::string only = prefix.empty() ? "" : resolve_job(store, prefix);
  std::vector<BandingResult> out;
  for (const auto& [job, axis] : jobs_with_profiles(store, sel)) {
    if (!only.empty() && job != only) continue;
    BandingResult r;
    r.job_id = job;
    r.axis = axis;
    r.quantity = axis == "y" ? "inertial_number" : "sigma_xy";
    r.series = load_profiles(store, job, axis, r.quantity);
    std::vector<double> measured;
    for (std::size_t t = 0; t < r.series.samples(); ++t)
      if (r.series.measured[t])
        measured.insert(measured.end(), r.series.values.begin() + t * r.series.bins,
                        r.series.values.begin() + (t + 1) * r.series.bins);
    // The global value per measured sample, from the job's time series when it is stored.
    std::vector<double> global;
    try {
      if (axis == "y") {
        const std::vector<double> g = job_series(store, job, "shear_rate"), s = job_series(store, job, "sigma_yy");
        for (std::size_t k = 0; k < std::min(g.size(), s.size()); ++k) global.push_back(s[k] > 0 ? g[k] / std::sqrt(s[k]) : NAN);
      } else {
        global = job_series(store, job, "sigma_xy");
      }
    } catch (const InputError&) {
      // No time series kept: the verdict goes without the global value.
    }
    r.verdict = banding_verdict(measured, r.series.bins, axis == "y" ? ProfileAxis::Y : ProfileAxis::Z, global);
    out.push_back(std::move(r));
  }
  if (out.empty())
    throw InputError(prefix.empty() ? "no finished job in " + store.path() +
                                          " has banding profiles (scenes with observables.profiles store them)"
                                    : "job " + prefix + " has no banding profiles in " + store.path());
  return out;
}

}  // namespace grains::analysis
