#pragma once
// Banding (paper Figs. 2, 3): a job's stored profiles as a space-time series, and the histogram
// of local I (y slabs: gradient bands) or local Sigma_xy (z slabs: vorticity bands) over the
// measured window, fitted by one and two Gaussians (the same verdict as the run's summary.json
// "banding" entry, recomputed from the store): bands formed or not, and their values.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/dataset.hpp"

namespace grains::analysis {

struct BandingResult {
  std::string job_id, axis, quantity;  // quantity: inertial_number (y) or sigma_xy (z)
  ProfileSeries series;                // all stored rows of that quantity
  nlohmann::json verdict;              // banding_verdict of the measured rows
};

// Every finished job with profiles (job_prefix: only that job).
std::vector<BandingResult> analyse_banding(campaign::Store& store, const Selection& selection,
                                           const std::string& job_prefix = "");

}  // namespace grains::analysis
