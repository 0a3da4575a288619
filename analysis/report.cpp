#include "analysis/report.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>

#include "analysis/banding.hpp"
#include "analysis/flow_exponents.hpp"
#include "analysis/reconstruction.hpp"
#include "analysis/slopes.hpp"
#include "campaign/text_table.hpp"
#include "core/error.hpp"

namespace grains::analysis {

namespace {

using campaign::csv_field;
using campaign::exact_number;
using campaign::short_number;
using campaign::with_error;

Cell opt_num(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? Cell::num(it->get<double>()) : Cell{};
}

std::vector<Section> protocol_sections(campaign::Store& store, const AnalysisOptions& o) {
  const std::vector<ProtocolCheck> checks = protocol_checks(store, o.selection);
  Section s;
  s.name = "protocol";
  s.title = "fixed-stress jobs that did not hold their protocol" +
            std::string(o.selection.keep_unheld ? " (kept in the curves: --keep-unheld)" : " (left out of every curve)");
  s.columns = {"job", "state_point", "protocol", "seed", "set_point", "shear_rate", "measured", "off_percent", "reason"};
  std::size_t held = 0;
  for (const ProtocolCheck& c : checks) {
    if (c.held) {
      ++held;
      continue;
    }
    s.rows.push_back({Cell::str(c.job_id.substr(0, 12)), Cell::str(c.state_point_id.substr(0, 12)), Cell::str(c.protocol),
                      Cell::num(static_cast<double>(c.seed)), Cell::num(c.set_point), Cell::num(c.shear_rate),
                      Cell::val({c.mean, c.stderr_}),
                      Cell::num(100 * (c.mean / c.set_point - 1)), Cell::str(c.reason)});
  }
  s.notes.push_back(std::to_string(held) + " of " + std::to_string(checks.size()) +
                    " fixed-stress jobs held their protocol: mean within 1 % of the set point or within 2 standard "
                    "errors of it, and no drift in phi, mu, I, sigma_yy, sigma_xy or the shear rate");
  return {s};
}

std::vector<Section> bistability_sections(campaign::Store& store, const AnalysisOptions& o) {
  std::vector<StatePoint> without_series;
  const std::vector<BistabilityResult> results = analyse_bistability(store, o.selection, o.bistability, &without_series);
  Section s;
  s.name = "bistability";
  s.title = "P(" + o.bistability.quantity + ") of each state point: one or two Gaussians (" +
            criterion_name(o.bistability.peaks.criterion) + " for correlated samples), peaks = stationary values";
  s.columns = {"state_point", "protocol", "phi", "shear_rate", "n", "samples", "inefficiency", "components",
               "delta_criterion", "peak_low", "peak_high", "weight_high", "bimodal_fraction", "ashman_d", "mean"};
  for (const BistabilityResult& r : results) {
    const PeakAnalysis& f = r.fit;
    Cell lo = Cell::val({f.peaks.front(), f.peak_stderr.front()});
    Cell hi = f.peaks.size() == 2 ? Cell::val({f.peaks[1], f.peak_stderr[1]}) : Cell{};
    Cell weight = f.chosen_components == 2 ? Cell::num(f.two.components[1].weight) : Cell{};
    Value mean = r.quantity == "sigma_xy" ? r.point.sigma_xy : Value{NAN, NAN};
    s.rows.push_back({Cell::str(r.point.state_point_id.substr(0, 12)), Cell::str(r.point.protocol),
                      Cell::num(r.point.set_phi), Cell::num(r.point.set_shear_rate), Cell::num(r.point.realisations),
                      Cell::num(static_cast<double>(r.series.size())), Cell::num(f.inefficiency),
                      Cell::num(f.chosen_components), Cell::num(f.criterion_one - f.criterion_two), lo, hi, weight,
                      f.chosen_components == 2 ? Cell::num(f.bimodal_fraction) : Cell{}, Cell::num(ashman_d(f.two)),
                      std::isfinite(mean.mean) ? Cell::val(mean) : Cell{}});
  }
  if (!without_series.empty()) {
    std::ostringstream w;
    w << without_series.size() << " state point(s) left out: the store kept no time series for their jobs (";
    for (std::size_t k = 0; k < without_series.size() && k < 6; ++k)
      w << (k ? "; " : "") << "phi " << without_series[k].set_phi << " at " << without_series[k].set_shear_rate;
    w << (without_series.size() > 6 ? "; ..." : "") << ")";
    s.notes.push_back(w.str());
  }
  if (o.bistability.drop_start_up) {
    std::ostringstream d;
    std::size_t n = 0;
    for (const BistabilityResult& r : results)
      if (r.dropped_start_up > 0)
        d << (n++ ? "; " : "") << "phi " << r.point.set_phi << " at " << r.point.set_shear_rate << ": "
          << r.dropped_start_up << " samples";
    s.notes.push_back("--drop-start-up: " +
                      (n == 0 ? std::string("no realisation was one_way_early, nothing dropped")
                              : "refitted without the samples before the switch of each one_way_early realisation (" +
                                    d.str() + ")"));
  }
  s.notes.push_back("delta_criterion = criterion(1 Gaussian) - criterion(2 Gaussians): > 0 chooses two. A chosen "
                    "two-component fit with a single maximum is one stationary value (peak_high empty).");
  s.notes.push_back("bimodal_fraction: block-bootstrap refits that keep two maxima; ashman_d = |m2 - m1| / "
                    "sqrt((s1^2 + s2^2) / 2) of the two-Gaussian fit (> 2: cleanly separated peaks; a skewed single "
                    "peak can pass the criterion with d < 2)");

  // Each realisation's visits to the two states, where the two-Gaussian fit has two.
  Section v;
  v.name = "state_visits";
  v.title = "visits of each realisation to the two states (" + o.bistability.quantity +
            "), where the two-Gaussian fit has two: two maxima chosen, or components a decade or more apart with "
            "ashman_d >= 2";
  v.columns = {"state_point", "phi", "shear_rate", "seed", "job", "samples", "threshold_low", "threshold_high",
               "starts_in", "switches", "first_switch", "low_fraction", "low_visits", "longest_low", "high_visits",
               "longest_high", "one_way_early"};
  std::size_t early = 0;
  for (const BistabilityResult& r : results)
    for (const RealisationVisits& rv : r.visits) {
      const StateVisits& x = rv.visits;
      early += x.one_way_early ? 1 : 0;
      v.rows.push_back({Cell::str(r.point.state_point_id.substr(0, 12)), Cell::num(r.point.set_phi),
                        Cell::num(r.point.set_shear_rate), Cell::num(static_cast<double>(rv.realisation.seed)),
                        Cell::str(rv.realisation.job_id.substr(0, 12)), Cell::num(static_cast<double>(x.samples)),
                        Cell::num(r.thresholds->lower), Cell::num(r.thresholds->upper),
                        Cell::str(x.starts_high ? "high" : "low"), Cell::num(x.switches),
                        x.first_switch >= 0 ? Cell::num(x.first_switch) : Cell{}, Cell::num(x.low_fraction),
                        Cell::num(x.low_visits), Cell::num(x.longest_low), Cell::num(x.high_visits),
                        Cell::num(x.longest_high), Cell::flag(x.one_way_early)});
    }
  if (v.rows.empty()) return {s};
  v.notes.push_back("a stretch in the low state ends when a sample rises above threshold_high, one in the high state "
                    "when a sample falls below threshold_low: one and two thirds of the way between the two "
                    "components, on a log axis when both are positive and a decade or more apart");
  v.notes.push_back("first_switch, longest_low, longest_high: strain within the measured window; visits include the "
                    "stretches cut by the window's ends");
  v.notes.push_back(std::to_string(early) +
                    " realisation(s) one_way_early: a single switch in the first 10 % of the window and no return, so "
                    "the window likely opens inside the start-up transient and the state fractions are biased");
  return {s, v};
}

std::vector<Section> reconstruction_sections(campaign::Store& store, const AnalysisOptions& o) {
  const std::vector<StatePoint> points = load_state_points(store, o.selection);
  const std::vector<FixedStressCurve> curves = fixed_stress_curves(points);
  if (curves.size() < 2)
    throw InputError("the reconstruction needs fixed_normal_stress state points at two or more sigma_yy; " +
                     store.path() + " has " + std::to_string(curves.size()));
  const std::vector<double> targets = o.phi_targets.empty() ? default_phi_targets(curves) : o.phi_targets;
  Section rec;
  rec.name = "reconstruction";
  rec.title = "fixed-volume curves reconstructed from the fixed-sigma_yy data (points of equal phi)";
  rec.columns = {"phi", "along", "set_sigma_yy", "shear_rate", "sigma_xy", "sigma_yy", "mu", "I", "multiple_crossings"};
  for (const FixedVolumeCurve& c : reconstruct_fixed_volume(curves, targets))
    for (const ReconstructedPoint& p : c.points)
      rec.rows.push_back({Cell::num(c.phi), Cell::str(along_name(p.along)), Cell::num(p.set_sigma_yy),
                          Cell::val(p.shear_rate), Cell::val(p.sigma_xy),
                          Cell::val(p.sigma_yy), Cell::val(p.mu), Cell::num(p.inertial_number),
                          Cell::flag(p.multiple_crossings)});
  std::ostringstream t;
  for (double v : targets) t << (t.tellp() > 0 ? ", " : "") << v;
  rec.notes.push_back("phi targets: " + t.str() + " (--phi to choose)");
  rec.notes.push_back("along sigma_yy: the crossing on a fixed-sigma_yy curve between two shear rates; along shear_rate: "
                      "at a shear rate two consecutive curves both sampled, between them (set_sigma_yy interpolated in ln)");

  Section cmp;
  cmp.name = "direct_comparison";
  cmp.title = "direct fixed-volume runs against the reconstruction at their phi and shear rate";
  cmp.columns = {"state_point", "phi", "shear_rate", "n", "sigma_xy", "reconstructed_sigma_xy", "z_sigma_xy",
                 "sigma_yy", "reconstructed_sigma_yy", "z_sigma_yy", "branch"};
  double z2_xy = 0, z2_yy = 0;  // sums of z^2 over the rows with a z
  std::size_t n_xy = 0, n_yy = 0;
  auto add_z = [](double z, double& sum, std::size_t& n) {
    if (std::isfinite(z)) sum += z * z, ++n;
  };
  for (const DirectComparison& c : compare_with_direct(curves, points)) {
    const StatePoint& d = c.direct;
    std::vector<Cell> base = {Cell::str(d.state_point_id.substr(0, 12)), Cell::num(d.set_phi), Cell::num(d.set_shear_rate),
                              Cell::num(d.realisations), Cell::val(d.sigma_xy)};
    if (c.reconstructed.empty()) {
      std::vector<Cell> row = base;
      row.insert(row.end(), {Cell::str("outside"), Cell{}, Cell::val(d.sigma_yy), Cell::str("outside"), Cell{}, Cell{}});
      cmp.rows.push_back(row);
    }
    for (std::size_t k = 0; k < c.reconstructed.size(); ++k) {
      add_z(c.z_sigma_xy[k], z2_xy, n_xy);
      add_z(c.z_sigma_yy[k], z2_yy, n_yy);
      std::vector<Cell> row = base;
      row.insert(row.end(), {Cell::val(c.reconstructed[k].sigma_xy), Cell::num(c.z_sigma_xy[k]), Cell::val(d.sigma_yy),
                             Cell::val(c.reconstructed[k].sigma_yy), Cell::num(c.z_sigma_yy[k]),
                             Cell::num(static_cast<double>(k + 1))});
      cmp.rows.push_back(row);
    }
  }
  cmp.notes.push_back("z = (direct - reconstructed) / combined standard error; 'outside': the shear rate is beyond "
                      "the reconstructed curve at that phi; several branches: an S-shaped curve");
  if (n_xy > 0) {
    std::ostringstream z;
    z << "sum of z^2 over the rows (every branch counted): sigma_xy " << short_number(z2_xy) << " over " << n_xy
      << ", sigma_yy " << short_number(z2_yy) << " over " << n_yy
      << " (the rows share fixed-sigma_yy data, so their z are correlated: a guide, not a chi-square test)";
    cmp.notes.push_back(z.str());
  }
  if (cmp.rows.empty()) cmp.notes.push_back("no fixed_volume state points in the store");
  return {rec, cmp};
}

std::vector<Section> slope_sections(campaign::Store& store, const AnalysisOptions& o) {
  const std::vector<StatePoint> points = load_state_points(store, o.selection);
  const std::vector<FixedStressCurve> curves = fixed_stress_curves(points);
  if (curves.empty())
    throw InputError("the slope windows need fixed_normal_stress state points; " + store.path() + " has none");
  const std::vector<FixedRateLine> lines = fixed_rate_lines(points);
  // Wet campaigns: the slopes against the viscous number J (dmu_dJ, dphi_dJ).
  const RateNumber x = rate_number_of(points);
  const std::string X = rate_number_name(x), dmu = "dmu_d" + X, dphi = "dphi_d" + X;
  const SlopeAnalysis a = analyse_slopes(curves, lines, x);
  Section sl;
  sl.name = "slopes";
  sl.title = "finite-difference slopes between consecutive state points";
  sl.columns = {"derivative", "at_fixed", "value", X + "_lo", X + "_hi", "slope", "significant"};
  for (const SlopeSet& set : a.sets)
    for (const Slope& s : set.slopes)
      sl.rows.push_back({Cell::str(set.derivative), Cell::str(set.family), Cell::num(set.family_value), Cell::num(s.x_lo),
                         Cell::num(s.x_hi), Cell::val(s.slope), Cell::flag(s.significant)});
  sl.notes.push_back("significant: |slope| > 2 standard errors");
  {
    // Many intervals: some pass 2 sigma with either sign by chance. A slope that is really zero
    // does so on one side with probability 1 - Phi(2) = 0.0228 (Gaussian errors).
    std::size_t n = 0;
    for (const SlopeSet& set : a.sets) n += set.slopes.size();
    std::ostringstream chance;
    chance << std::setprecision(2) << "by chance: of these " << n << " intervals, a slope that is really zero passes "
           << "2 sigma with a given sign on about " << 0.0228 * static_cast<double>(n)
           << " (one-sided probability 0.0228 each), so a lone significant interval is not by itself a window";
    sl.notes.push_back(chance.str());
  }

  Section win;
  win.name = "windows";
  win.title = "windows of " + X + " where a slope has one sign (pink: " + dmu + " < 0 at fixed sigma_yy; green: " + dphi +
              " > 0 at fixed shear_rate)";
  win.columns = {"derivative", "at_fixed", "value", "sign", X + "_lo", X + "_hi", "intervals", "significant_intervals",
                 "holm_p", "tested"};
  for (const Window& w : a.windows)
    win.rows.push_back({Cell::str(w.derivative), Cell::str(w.family), Cell::num(w.family_value), Cell::num(w.sign),
                        Cell::num(w.x_lo), Cell::num(w.x_hi), Cell::num(w.intervals), Cell::num(w.significant_intervals),
                        Cell::num(w.holm_p), Cell::num(w.tested)});
  win.notes.push_back("holm_p: the smallest Holm-adjusted one-sided p-value of the window's intervals, among all "
                      "`tested` intervals of its derivative at that kind of fixed quantity (every curve's); a window "
                      "holds at family-wise error 5% when holm_p < 0.05");
  auto count = [&](const std::string& d, const char* family, int sign) {
    int n = 0;
    for (const Window& w : a.windows) n += w.derivative == d && w.family == family && w.sign == sign;
    return n;
  };
  win.notes.push_back(dmu + " < 0 at fixed sigma_yy: " + std::to_string(count(dmu, "sigma_yy", -1)) + " window(s); " +
                      dphi + " > 0 at fixed shear_rate: " + std::to_string(count(dphi, "shear_rate", 1)) + " window(s)");

  Section id;
  id.name = "slope_identity";
  id.title = "dSigma_yy/dgdot|phi: (2 Sigma_yy/gdot)(dphi/dI|Sigma)/(dphi/dI|gdot) against the reconstructed curves";
  id.columns = {"phi", "sigma_yy_lo", "sigma_yy_hi", "shear_rate_mid", "I_mid", "dphi_dI_at_sigma_yy",
                "dphi_dI_at_shear_rate", "predicted", "reconstructed", "same_sign", "same_cell"};
  if (curves.size() >= 2) {
    const std::vector<double> targets = o.phi_targets.empty() ? default_phi_targets(curves) : o.phi_targets;
    for (const IdentityCheck& c : check_slope_identity(curves, targets))
      id.rows.push_back({Cell::num(c.phi), Cell::num(c.set_sigma_yy_lo), Cell::num(c.set_sigma_yy_hi),
                         Cell::num(c.shear_rate_mid), Cell::num(c.inertial_number_mid), Cell::val(c.dphi_dI_at_sigma),
                         Cell::val(c.dphi_dI_at_rate), Cell::val(c.predicted), Cell::val(c.reconstructed),
                         Cell::flag(c.same_sign), Cell::flag(c.same_cell)});
  }
  id.notes.push_back("partial derivatives bilinear in (ln gdot, ln sigma_yy) in the grid cell at the segment midpoint; "
                     "errors: Monte Carlo over the phi errors (robust spread)");
  id.notes.push_back("same_cell = 1: both crossings lie in the midpoint's grid cell, where the bilinear prediction equals "
                     "the reconstructed secant identically; rows with 0 compare different data (curvature of phi)");
  if (id.rows.empty()) id.notes.push_back("no reconstructed segment lies inside a grid cell of shared shear rates");
  return {sl, win, id};
}

std::vector<Section> flow_sections(campaign::Store& store, const AnalysisOptions& o) {
  const std::vector<StatePoint> points = load_state_points(store, o.selection);
  const std::vector<FlowExponent> ex = flow_exponents(points, o.fit_max_rate);
  if (ex.empty())
    throw InputError("the flow exponents need fixed_volume state points at two or more shear rates of one phi; " +
                     store.path() + " has none");
  Section s;
  s.name = "flow_exponents";
  s.title = "rate exponents of the fixed-volume flow curves, n = d ln Sigma / d ln shear_rate at fixed phi";
  s.columns = {"phi", "quantity", "kind", "shear_rate_lo", "shear_rate_hi", "points", "exponent", "chi2_per_dof"};
  for (const FlowExponent& e : ex)
    s.rows.push_back({Cell::num(e.phi), Cell::str(e.quantity), Cell::str(e.fit ? "fit" : "local"), Cell::num(e.rate_lo),
                      Cell::num(e.rate_hi), Cell::num(e.points), Cell::val(e.exponent),
                      e.fit ? Cell::num(e.chi2_per_dof) : Cell{}});
  std::ostringstream t;
  t << "local: between consecutive rates, error from the two points' relative errors; fit: weighted least squares of "
       "ln Sigma on ln shear_rate over the rates <= "
    << o.fit_max_rate << " (--fit-max-rate), three or more points";
  s.notes.push_back(t.str());
  s.notes.push_back("the paper (Ness & Fielding): Sigma_xy ~ shear_rate^2 (n = 2) for phi <= 0.593, rate independent "
                    "(n = 0) for phi >= 0.605");
  return {s};
}

std::vector<Section> banding_sections(campaign::Store& store, const AnalysisOptions& o) {
  Section s;
  s.name = "banding";
  s.title = "local I (y slabs) / local sigma_xy (z slabs) histograms: one or two Gaussians";
  s.columns = {"job_id", "axis", "quantity", "samples", "global", "components", "histogram_bimodal", "coexistence",
               "bands_formed", "low_band", "high_band", "spatial_spread"};
  for (const BandingResult& r : analyse_banding(store, o.selection, o.job)) {
    const nlohmann::json& v = r.verdict;
    Cell global;
    if (v.contains("global")) global = Cell::val({v["global"]["mean"].get<double>(), v["global"]["stderr"].get<double>()});
    Cell lo, hi;
    if (v.value("histogram_bimodal", false)) {
      const auto& p = v["peaks"];
      lo = Cell::val({p[0]["value"].get<double>(), p[0]["stderr"].is_number() ? p[0]["stderr"].get<double>() : NAN});
      hi = Cell::val({p[1]["value"].get<double>(), p[1]["stderr"].is_number() ? p[1]["stderr"].get<double>() : NAN});
    } else if (v.contains("peaks") && !v["peaks"].empty()) {
      const auto& p = v["peaks"][0];
      lo = Cell::val({p["value"].get<double>(), p["stderr"].is_number() ? p["stderr"].get<double>() : NAN});
    }
    // Spatial spread of the time-averaged profile (max - min over slabs): a stationary band shows here.
    double pmin = INFINITY, pmax = -INFINITY;
    for (const auto& x : v["time_averaged_profile"])
      if (x.is_number()) {
        pmin = std::min(pmin, x.get<double>());
        pmax = std::max(pmax, x.get<double>());
      }
    s.rows.push_back({Cell::str(r.job_id.substr(0, 12)), Cell::str(r.axis), Cell::str(r.quantity),
                      opt_num(v, "samples"), global, opt_num(v, "components"),
                      Cell::flag(v.value("histogram_bimodal", false)), opt_num(v, "coexistence_fraction"),
                      Cell::flag(v.value("bands_formed", false)), lo, hi,
                      std::isfinite(pmax - pmin) ? Cell::num(pmax - pmin) : Cell{}});
  }
  s.notes.push_back("histogram_bimodal: the chosen fit of the space-time histogram has two maxima (low_band, high_band; "
                    "low_band alone: its single maximum); coexistence: fraction of samples with a quarter of the slabs "
                    "or more on each side of the minimum between them; bands_formed: bimodal and coexistence >= 0.5");
  s.notes.push_back("spatial_spread: max - min over slabs of the time-averaged profile");
  return {s};
}

std::string cell_text(const Cell& c) {
  switch (c.kind) {
    case Cell::Kind::Null: return "";
    case Cell::Kind::Text: return c.text;
    case Cell::Kind::Number:
      if (c.error && std::isfinite(*c.error)) return with_error(c.number, c.error);
      return std::isfinite(c.number) ? short_number(c.number) : "";
  }
  return "";
}

nlohmann::json cell_json(const Cell& c) {
  if (c.kind == Cell::Kind::Text) return c.text;
  if (c.kind == Cell::Kind::Number && std::isfinite(c.number)) return c.number;
  return nullptr;
}

}  // namespace

std::vector<Section> run_analyses(campaign::Store& store, const AnalysisOptions& o) {
  if (o.selection.campaign) {  // a misspelt campaign is an error, not a page of empty sections
    const std::vector<std::string> names = store.campaign_names();
    if (std::find(names.begin(), names.end(), *o.selection.campaign) == names.end()) {
      std::string list;
      for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
      throw InputError("campaign '" + *o.selection.campaign + "' is not in " + store.path() + "; it holds: " +
                       (list.empty() ? "none" : list));
    }
  }
  std::vector<Section> out;
  const bool alone = o.what.size() == 1;
  for (const std::string& w : o.what) {
    std::vector<Section> got;
    try {
      if (w == "protocol") got = protocol_sections(store, o);
      else if (w == "bistability") got = bistability_sections(store, o);
      else if (w == "reconstruction") got = reconstruction_sections(store, o);
      else if (w == "slopes") got = slope_sections(store, o);
      else if (w == "flow") got = flow_sections(store, o);
      else if (w == "banding") got = banding_sections(store, o);
      else throw InputError("unknown analysis '" + w + "'; allowed: protocol, bistability, reconstruction, slopes, flow, banding");
    } catch (const InputError& e) {
      if (alone) throw;
      Section s;
      s.name = w;
      s.title = w + ": not available";
      s.notes.push_back(e.what());
      got = {s};
    }
    out.insert(out.end(), got.begin(), got.end());
  }
  return out;
}

std::string format_sections(const std::vector<Section>& sections, const std::string& format) {
  std::ostringstream o;
  if (format == "json") {
    nlohmann::json doc = nlohmann::json::object();
    for (const Section& s : sections) {
      nlohmann::json rows = nlohmann::json::array();
      for (const auto& r : s.rows) {
        nlohmann::json row = nlohmann::json::object();
        for (std::size_t c = 0; c < s.columns.size() && c < r.size(); ++c) {
          row[s.columns[c]] = cell_json(r[c]);
          if (r[c].error) row[s.columns[c] + "_stderr"] = std::isfinite(*r[c].error) ? nlohmann::json(*r[c].error) : nlohmann::json();
        }
        rows.push_back(row);
      }
      doc[s.name] = {{"title", s.title}, {"rows", rows}, {"notes", s.notes}};
    }
    o << doc.dump(2) << "\n";
    return o.str();
  }
  if (format == "csv") {
    std::size_t with_rows = 0;
    for (const Section& s : sections) with_rows += !s.columns.empty();
    if (with_rows != 1)
      throw InputError("--format csv writes one table; this analysis has " + std::to_string(with_rows) +
                       " (" + [&] {
                         std::string n;
                         for (const Section& s : sections) n += (n.empty() ? "" : ", ") + s.name;
                         return n;
                       }() + "): use --format json, or --section NAME");
    for (const Section& s : sections) {
      if (s.columns.empty()) continue;
      // Which columns carry errors (any row).
      std::vector<bool> err(s.columns.size(), false);
      for (const auto& r : s.rows)
        for (std::size_t c = 0; c < r.size() && c < err.size(); ++c) err[c] = err[c] || r[c].error.has_value();
      std::string line;
      for (std::size_t c = 0; c < s.columns.size(); ++c) {
        line += (c ? "," : "") + csv_field(s.columns[c]);
        if (err[c]) line += "," + csv_field(s.columns[c] + "_stderr");
      }
      o << line << "\n";
      for (const auto& r : s.rows) {
        line.clear();
        for (std::size_t c = 0; c < s.columns.size(); ++c) {
          const Cell& x = c < r.size() ? r[c] : Cell{};
          line += c ? "," : "";
          if (x.kind == Cell::Kind::Text) line += csv_field(x.text);
          else if (x.kind == Cell::Kind::Number && std::isfinite(x.number)) line += exact_number(x.number);
          if (err[c]) line += "," + (x.error && std::isfinite(*x.error) ? exact_number(*x.error) : std::string());
        }
        o << line << "\n";
      }
    }
    return o.str();
  }
  if (format != "table") throw InputError("unknown format '" + format + "'; allowed: table, csv, json");
  for (const Section& s : sections) {
    o << "== " << s.name << ": " << s.title << "\n";
    if (!s.columns.empty()) {
      campaign::TextTable t;
      t.header = s.columns;
      t.right_align.assign(s.columns.size(), true);
      for (const auto& r : s.rows) {
        std::vector<std::string> cells;
        for (const Cell& c : r) cells.push_back(cell_text(c));
        t.rows.push_back(cells);
      }
      o << (s.rows.empty() ? "  (no rows)\n" : t.render("  "));
    }
    for (const std::string& n : s.notes) o << "  note: " << n << "\n";
    o << "\n";
  }
  return o.str();
}

}  // namespace grains::analysis
