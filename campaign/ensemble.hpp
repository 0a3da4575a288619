#pragma once
// The one rule for averaging a quantity over the realisations (seeds) of a state point, used by
// `grains query --ensemble` and by every analysis (analysis/dataset.cpp) alike: the mean of the
// job means, and its standard error by an explicit rule (docs/campaign.md "Ensemble errors").
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace grains::campaign {

enum class EnsembleError {
  // max(across, within), the default: across = sample sd / sqrt(n) (n >= 2, else 0), within =
  // sqrt(sum se_i^2) / n (the runs' own errors propagated). Two or three seeds alone give a
  // very uncertain scatter; the runs' errors keep it from being read as small.
  Larger,
  // across only: sample sd / sqrt(n), none for a single realisation (the SQL view `ensemble`).
  Across,
};
EnsembleError parse_ensemble_error(const std::string& name);  // "larger" | "across"; InputError naming --error-rule
const char* ensemble_error_name(EnsembleError rule);

struct EnsembleStat {
  double mean = 0;
  std::optional<double> stderr_;
  int n = 0;  // realisations with a finite mean
};
// (job mean, job stderr) of each realisation; non-finite means are skipped, a non-finite job
// stderr counts as 0 in `within`. n = 0: mean NaN, no error.
EnsembleStat ensemble_stat(const std::vector<std::pair<double, double>>& jobs, EnsembleError rule = EnsembleError::Larger);

}  // namespace grains::campaign
