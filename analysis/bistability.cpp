#include "analysis/bistability.hpp"

#include <algorithm>

#include "core/error.hpp"

namespace grains::analysis {

BistabilityResult analyse_series(const StatePoint& point, const std::string& quantity, std::vector<double> series,
                                 const BistabilityOptions& o) {
  BistabilityResult r;
  r.point = point;
  r.quantity = quantity;
  r.series = std::move(series);
  try {
    r.fit = analyse_peaks(r.series, o.peaks);
  } catch (const std::invalid_argument& e) {
    throw InputError("state point " + point.state_point_id.substr(0, 12) + ": " + e.what());
  }
  r.histogram = make_histogram(r.series, o.histogram_bins);
  return r;
}

std::vector<BistabilityResult> analyse_bistability(campaign::Store& store, const Selection& sel,
                                                   const BistabilityOptions& o, std::vector<StatePoint>* without_series) {
  const std::vector<StatePoint> points = load_state_points(store, sel);
  std::vector<BistabilityResult> out;
  std::size_t unseries = 0, of_protocols = 0;
  for (const StatePoint& p : points) {
    if (!o.protocols.empty() && std::find(o.protocols.begin(), o.protocols.end(), p.protocol) == o.protocols.end())
      continue;
    ++of_protocols;
    if (o.include && !o.include(p)) continue;
    std::vector<double> pooled;
    for (const std::string& job : p.job_ids) {
      const std::vector<double> s = stored_job_series(store, job, o.quantity);
      pooled.insert(pooled.end(), s.begin(), s.end());
    }
    if (pooled.empty()) {
      ++unseries;
      if (without_series) without_series->push_back(p);
      continue;
    }
    out.push_back(analyse_series(p, o.quantity, std::move(pooled), o));
  }
  if (out.empty() && unseries > 0)
    throw InputError(std::to_string(unseries) + " state point(s) in " + store.path() +
                     " would do, but the store kept no measured time series for their jobs (store.timeseries = "
                     "\"none\", or dropped when the store was packed)");
  if (out.empty() && of_protocols == 0) {
    std::string which;
    for (const std::string& s : o.protocols) which += (which.empty() ? "" : ", ") + s;
    throw InputError("no finished " + (which.empty() ? std::string("") : which + " ") + "state points in " + store.path() +
                     " for the bistability analysis");
  }
  return out;
}

}  // namespace grains::analysis
