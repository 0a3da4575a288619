#include "campaign/ensemble.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace grains::campaign {

EnsembleError parse_ensemble_error(const std::string& name) {
  if (name == "larger") return EnsembleError::Larger;
  if (name == "across") return EnsembleError::Across;
  throw InputError("--error-rule '" + name + "': allowed: larger (max of the scatter across realisations and the "
                   "runs' own errors, the default) or across (the scatter only)");
}

const char* ensemble_error_name(EnsembleError rule) { return rule == EnsembleError::Larger ? "larger" : "across"; }

EnsembleStat ensemble_stat(const std::vector<std::pair<double, double>>& jobs, EnsembleError rule) {
  EnsembleStat out;
  double s = 0, s2 = 0;
  for (const auto& [m, e] : jobs) {
    if (!std::isfinite(m)) continue;
    s += m;
    s2 += std::isfinite(e) ? e * e : 0.0;
    ++out.n;
  }
  if (out.n == 0) {
    out.mean = NAN;
    return out;
  }
  out.mean = s / out.n;
  std::optional<double> across;
  if (out.n >= 2) {
    double ss = 0;
    for (const auto& [m, e] : jobs)
      if (std::isfinite(m)) ss += (m - out.mean) * (m - out.mean);
    across = std::sqrt(ss / (out.n - 1) / out.n);
  }
  if (rule == EnsembleError::Across) out.stderr_ = across;
  else out.stderr_ = std::max(across.value_or(0.0), std::sqrt(s2) / out.n);
  return out;
}

}  // namespace grains::campaign
