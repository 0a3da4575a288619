#include "analysis/bistability.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace grains::analysis {

double ashman_d(const MixtureFit& two) {
  if (two.components.size() != 2) return NAN;
  const GaussianComponent &a = two.components[0], &b = two.components[1];
  return std::fabs(b.mean - a.mean) / std::sqrt(0.5 * (a.sigma * a.sigma + b.sigma * b.sigma));
}

bool has_two_states(const PeakAnalysis& fit) {
  if (fit.two.components.size() != 2 || fit.two.components[0].mean == fit.two.components[1].mean) return false;
  if (fit.bistable()) return true;
  const double lo = std::min(fit.two.components[0].mean, fit.two.components[1].mean),
               hi = std::max(fit.two.components[0].mean, fit.two.components[1].mean);
  return decades_apart(lo, hi) && ashman_d(fit.two) >= 2;
}

namespace {

BistabilityResult fit_series(const StatePoint& point, const std::string& quantity, std::vector<double> series,
                             const BistabilityOptions& o, std::vector<RealisationSeries> realisations) {
  BistabilityResult r;
  r.point = point;
  r.quantity = quantity;
  r.series = std::move(series);
  if (realisations.empty()) {
    RealisationSeries all;
    all.job_id = point.job_ids.size() == 1 ? point.job_ids.front() : "";
    all.count = r.series.size();
    realisations.push_back(all);
  }
  r.realisations = std::move(realisations);
  try {
    r.fit = analyse_peaks(r.series, o.peaks);
  } catch (const std::invalid_argument& e) {
    throw InputError("state point " + point.state_point_id.substr(0, 12) + ": " + e.what());
  }
  r.histogram = make_histogram(r.series, o.histogram_bins);
  if (has_two_states(r.fit)) {
    r.thresholds = visit_thresholds(r.fit.two.components[0].mean, r.fit.two.components[1].mean);
    for (const RealisationSeries& part : r.realisations) {
      if (part.count == 0 || part.begin + part.count > r.series.size()) continue;
      const std::vector<double> x(r.series.begin() + static_cast<std::ptrdiff_t>(part.begin),
                                  r.series.begin() + static_cast<std::ptrdiff_t>(part.begin + part.count));
      r.visits.push_back({part, segment_states(x, *r.thresholds, part.sample_strain)});
    }
  }
  return r;
}

}  // namespace

BistabilityResult analyse_series(const StatePoint& point, const std::string& quantity, std::vector<double> series,
                                 const BistabilityOptions& o, std::vector<RealisationSeries> realisations) {
  BistabilityResult r = fit_series(point, quantity, std::move(series), o, std::move(realisations));
  if (!o.drop_start_up) return r;
  // Each one_way_early realisation from its switch on; the others whole.
  std::vector<double> kept;
  std::vector<RealisationSeries> parts;
  std::size_t dropped = 0;
  for (RealisationSeries part : r.realisations) {
    std::size_t skip = 0;
    for (const RealisationVisits& v : r.visits)
      if (v.realisation.begin == part.begin && v.visits.one_way_early)
        skip = static_cast<std::size_t>(std::llround(v.visits.first_switch / part.sample_strain));
    skip = std::min(skip, part.count);
    dropped += skip;
    const auto from = r.series.begin() + static_cast<std::ptrdiff_t>(part.begin + skip);
    part.count -= skip;
    part.begin = kept.size();
    kept.insert(kept.end(), from, from + static_cast<std::ptrdiff_t>(part.count));
    if (part.count > 0) parts.push_back(part);
  }
  if (dropped == 0) return r;
  BistabilityResult refit = fit_series(point, quantity, std::move(kept), o, std::move(parts));
  refit.dropped_start_up = dropped;
  return refit;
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
    std::vector<RealisationSeries> parts;
    for (const std::string& job : p.job_ids) {
      const std::vector<double> s = stored_job_series(store, job, o.quantity);
      if (s.empty()) continue;
      RealisationSeries part;
      part.job_id = job;
      campaign::Statement seed = store.db().prepare("SELECT seed FROM jobs WHERE job_id = ?");
      seed.bind(1, job);
      if (seed.step()) part.seed = static_cast<std::uint64_t>(seed.integer(0));
      part.begin = pooled.size();
      part.count = s.size();
      part.sample_strain = job_sample_strain(store, job);
      parts.push_back(part);
      pooled.insert(pooled.end(), s.begin(), s.end());
    }
    if (pooled.empty()) {
      ++unseries;
      if (without_series) without_series->push_back(p);
      continue;
    }
    out.push_back(analyse_series(p, o.quantity, std::move(pooled), o, std::move(parts)));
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
