#include "run/summary.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/error.hpp"
#include "stats/trend.hpp"
#include "version.hpp"

namespace grains {

const std::vector<double>& SeriesSet::get(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return values[k];
  throw std::logic_error("no series " + name);
}

SeriesSet measured_series(const std::vector<Sample>& samples, bool wet) {
  SeriesSet s;
  auto add = [&](const std::string& name, auto get) {
    s.names.push_back(name);
    std::vector<double> v;
    v.reserve(samples.size());
    for (const Sample& x : samples) v.push_back(get(x));
    s.values.push_back(std::move(v));
  };
  add("sigma_xy", [](const Sample& x) { return x.pair().xy(); });
  add("sigma_yy", [](const Sample& x) { return x.pair().yy(); });
  add("sigma_xx", [](const Sample& x) { return x.pair().xx(); });
  add("sigma_zz", [](const Sample& x) { return x.pair().zz(); });
  add("pressure", [](const Sample& x) { return x.pair().pressure(); });
  if (wet) {
    add("contact_sigma_xy", [](const Sample& x) { return x.contact.xy(); });
    add("contact_sigma_yy", [](const Sample& x) { return x.contact.yy(); });
    add("lubrication_sigma_xy", [](const Sample& x) { return x.lubrication.xy(); });
    add("lubrication_sigma_yy", [](const Sample& x) { return x.lubrication.yy(); });
  }
  add("kinetic_sigma_xy", [](const Sample& x) { return x.kinetic.xy(); });
  add("kinetic_sigma_yy", [](const Sample& x) { return x.kinetic.yy(); });
  add("total_sigma_xy", [](const Sample& x) { return x.pair().xy() + x.kinetic.xy(); });
  add("total_sigma_yy", [](const Sample& x) { return x.pair().yy() + x.kinetic.yy(); });
  add("phi", [](const Sample& x) { return x.phi; });
  add("z", [](const Sample& x) { return x.z.z; });
  add("z_without_rattlers", [](const Sample& x) { return x.z.z_without_rattlers; });
  add("rattler_fraction", [](const Sample& x) { return x.z.rattler_fraction; });
  add("kinetic_energy", [](const Sample& x) { return x.energy.translational; });
  add("rotational_energy", [](const Sample& x) { return x.energy.rotational; });
  add("shear_rate", [](const Sample& x) { return x.shear_rate; });
  add("ly", [](const Sample& x) { return x.ly; });
  return s;
}

BlockEstimate estimate(const SeriesSet& s, const std::string& name, double viscosity) {
  if (name == "viscous_number") {
    BlockEstimate e = ratio_block_average(s.get("shear_rate"), s.get("sigma_yy"));
    e.mean *= viscosity;
    e.stderr_ *= viscosity;
    return e;
  }
  if (name == "mu") return ratio_block_average(s.get("sigma_xy"), s.get("sigma_yy"));
  if (name == "total_mu") return ratio_block_average(s.get("total_sigma_xy"), s.get("total_sigma_yy"));
  if (name == "inertial_number") return inertial_number_block_average(s.get("shear_rate"), s.get("sigma_yy"));
  return block_average(s.get(name));
}

BlockEstimate estimate(const std::vector<Sample>& samples, const std::string& name) {
  return estimate(measured_series(samples), name);
}

nlohmann::json estimate_json(const BlockEstimate& e, double sample_strain) {
  return {{"mean", e.mean},
          {"stderr", e.stderr_},
          {"effective_samples", e.effective_samples},
          {"correlation_strain", e.inefficiency * sample_strain},
          {"converged", e.converged}};
}

nlohmann::json steady_state_json(const std::vector<Sample>& measured, double sample_strain, double viscosity) {
  const bool wet = viscosity > 0;
  const SeriesSet s = measured_series(measured, wet);
  nlohmann::json out = nlohmann::json::object();
  nlohmann::json drifting = nlohmann::json::array();
  std::vector<std::string> names = s.names;
  names.insert(names.end(), {"mu", "total_mu", "inertial_number"});
  if (wet) names.push_back("viscous_number");
  for (const std::string& name : names) {
    const BlockEstimate e = estimate(s, name, viscosity);
    nlohmann::json j = estimate_json(e, sample_strain);
    // Drift test on the series itself (for the derived ones, on their linearised series).
    std::vector<double> series;
    if (name == "mu" || name == "total_mu" || name == "inertial_number" || name == "viscous_number") {
      const bool total = name == "total_mu", rate = name == "inertial_number" || name == "viscous_number";
      const auto& a = rate ? s.get("shear_rate") : s.get(total ? "total_sigma_xy" : "sigma_xy");
      const auto& b = s.get(total ? "total_sigma_yy" : "sigma_yy");
      for (std::size_t k = 0; k < a.size(); ++k)
        series.push_back(name == "inertial_number" ? a[k] / std::sqrt(std::max(1e-300, b[k])) : a[k] / b[k]);
    } else {
      series = s.get(name);
    }
    const Trend t = trend_test(series, e);
    j["trend"] = {{"change_over_window", t.change}, {"t_statistic", t.t},  {"blocks", t.blocks},
                  {"p_value", t.p_value},           {"drifting", t.drifting}};
    if (t.drifting) drifting.push_back(name);
    out[name] = j;
  }
  out["drifting"] = drifting;
  if (wet) {
    // Wet units (MODEL.md §1): tau_V = eta a / k, so gdot_w = eta gdot_d and St = gdot_d^2 / gdot_w.
    const BlockEstimate g = block_average(s.get("shear_rate"));
    out["viscosity"] = viscosity;
    out["viscous_shear_rate"] = {{"mean", viscosity * g.mean}, {"stderr", viscosity * g.stderr_}};
    out["stokes_number"] = {{"mean", g.mean / viscosity}, {"stderr", g.stderr_ / viscosity}};
  }

  // Error against run time: the estimate over growing prefixes of the measured window.
  nlohmann::json cost = nlohmann::json::object();
  const std::size_t n = measured.size();
  if (n >= 16) {
    const double cpu0 = measured.front().cpu_seconds, strain0 = measured.front().strain - sample_strain;
    for (const char* name : {"sigma_xy", "sigma_yy", "mu", "phi", "z", "shear_rate", "inertial_number"}) {
      nlohmann::json rows = nlohmann::json::array();
      std::size_t previous = 0;
      for (std::size_t m : {n / 16, n / 8, n / 4, n / 2, n}) {
        if (m < 8 || m == previous) continue;
        previous = m;
        const std::vector<Sample> prefix(measured.begin(), measured.begin() + m);
        const BlockEstimate e = estimate(prefix, name);
        const Sample& last = prefix.back();
        rows.push_back({{"measured_strain", last.strain - strain0},
                        {"cpu_seconds", last.cpu_seconds - cpu0},
                        {"mean", e.mean},
                        {"stderr", e.stderr_},
                        {"relative_error", e.mean != 0 ? std::fabs(e.stderr_ / e.mean) : 0.0}});
      }
      cost[name] = rows;
    }
  }
  out["error_vs_cost"] = cost;
  return out;
}

namespace {

static_assert(kDriftFalseAlarm == 0.0027, "kDriftRule states the threshold");
const char* const kDriftRule =
    "drifting: Student-t p < 0.0027 (blocks - 2 degrees of freedom, blocks from the detrended series) and the "
    "fitted change over the window > 2 standard errors of the mean";

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

std::vector<std::string> string_list(const nlohmann::json& j) {
  std::vector<std::string> out;
  if (j.is_array())
    for (const auto& v : j)
      if (v.is_string()) out.push_back(v.get<std::string>());
  return out;
}

}  // namespace

std::vector<Sample> read_measured_samples(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot read " + path);
  std::string line;
  if (!std::getline(in, line)) throw InputError(path + " is empty (no header)");
  const std::vector<std::string> header = split_csv_line(line);
  auto column = [&](const std::string& name, bool required) -> int {
    for (std::size_t k = 0; k < header.size(); ++k)
      if (header[k] == name) return static_cast<int>(k);
    if (required) throw InputError(path + ": no column '" + name + "' in the header");
    return -1;
  };
  const int c_step = column("step", true), c_time = column("time", true), c_strain = column("strain", true),
            c_measured = column("measured", true), c_xy = column("sigma_xy", true), c_yy = column("sigma_yy", true),
            c_xx = column("sigma_xx", true), c_zz = column("sigma_zz", true), c_xz = column("sigma_xz", true),
            c_yz = column("sigma_yz", true), c_kxy = column("kinetic_sigma_xy", true),
            c_kyy = column("kinetic_sigma_yy", true), c_kxx = column("kinetic_sigma_xx", true),
            c_kzz = column("kinetic_sigma_zz", true), c_phi = column("phi", true), c_z = column("z", true),
            c_zr = column("z_without_rattlers", true), c_rf = column("rattler_fraction", true),
            c_ke = column("kinetic_energy", true), c_re = column("rotational_energy", true), c_ly = column("ly", true),
            c_rate = column("shear_rate", true), c_cpu = column("cpu_seconds", true),
            c_lxy = column("lubrication_sigma_xy", false), c_lyy = column("lubrication_sigma_yy", false);
  std::vector<Sample> out;
  std::size_t row = 0;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    const std::vector<std::string> cells = split_csv_line(line);
    if (cells.size() < header.size())
      throw InputError(path + ": data row " + std::to_string(row) + " has " + std::to_string(cells.size()) + " of " +
                       std::to_string(header.size()) + " columns");
    auto num = [&](int c) {
      const std::string& t = cells[static_cast<std::size_t>(c)];
      char* end = nullptr;
      const double v = std::strtod(t.c_str(), &end);
      if (t.empty() || end != t.c_str() + t.size())
        throw InputError(path + ": data row " + std::to_string(row) + ", column '" + header[static_cast<std::size_t>(c)] +
                         "': '" + t + "' is not a number");
      return v;
    };
    if (num(c_measured) != 1) continue;
    Sample s;
    s.step = static_cast<long>(num(c_step));
    s.time = num(c_time);
    s.strain = num(c_strain);
    // The file has the pair stress (contact + lubrication); StressTensor keeps tension positive.
    StressTensor pair;
    pair.sigma[0] = -num(c_xx);
    pair.sigma[4] = -num(c_yy);
    pair.sigma[8] = -num(c_zz);
    pair.sigma[1] = pair.sigma[3] = num(c_xy);
    pair.sigma[2] = pair.sigma[6] = num(c_xz);
    pair.sigma[5] = pair.sigma[7] = num(c_yz);
    s.contact = pair;
    if (c_lxy >= 0 && c_lyy >= 0) {
      s.lubrication.sigma[1] = s.lubrication.sigma[3] = num(c_lxy);
      s.lubrication.sigma[4] = -num(c_lyy);
      s.contact.sigma[1] -= s.lubrication.sigma[1];
      s.contact.sigma[3] -= s.lubrication.sigma[3];
      s.contact.sigma[4] -= s.lubrication.sigma[4];
    }
    s.kinetic.sigma[0] = -num(c_kxx);
    s.kinetic.sigma[4] = -num(c_kyy);
    s.kinetic.sigma[8] = -num(c_kzz);
    s.kinetic.sigma[1] = s.kinetic.sigma[3] = num(c_kxy);
    s.phi = num(c_phi);
    s.z.z = num(c_z);
    s.z.z_without_rattlers = num(c_zr);
    s.z.rattler_fraction = num(c_rf);
    s.energy.translational = num(c_ke);
    s.energy.rotational = num(c_re);
    s.ly = num(c_ly);
    s.shear_rate = num(c_rate);
    s.cpu_seconds = num(c_cpu);
    out.push_back(s);
  }
  return out;
}

bool has_calibrated_drift_test(const nlohmann::json& summary) {
  // A summary with no trends at all has nothing to retest.
  for (const auto& [name, q] : summary.items())
    if (q.is_object() && q.contains("trend") && (!q["trend"].is_object() || !q["trend"].contains("p_value"))) return false;
  return true;
}

DriftRetest retest_drift(const nlohmann::json& summary, const std::vector<Sample>& measured) {
  if (!summary.is_object()) throw InputError("the summary is not a JSON object");
  const nlohmann::json* run = summary.contains("scene") && summary["scene"].contains("run") ? &summary["scene"]["run"] : nullptr;
  if (!run || !run->contains("sample_every_strain") || !(*run)["sample_every_strain"].is_number())
    throw InputError("the summary has no scene.run.sample_every_strain");
  const double sample_strain = (*run)["sample_every_strain"].get<double>();
  const double viscosity = summary.contains("viscosity") && summary["viscosity"].is_number() ? summary["viscosity"].get<double>() : 0.0;
  if (summary.contains("samples") && summary["samples"].is_number_integer() &&
      summary["samples"].get<std::size_t>() != measured.size())
    throw InputError("the time series has " + std::to_string(measured.size()) + " measured samples, the summary " +
                     std::to_string(summary["samples"].get<std::size_t>()));
  const nlohmann::json fresh = steady_state_json(measured, sample_strain, viscosity);
  DriftRetest r;
  r.summary = summary;
  r.before = string_list(summary.value("drifting", nlohmann::json::array()));
  for (auto& [name, q] : r.summary.items()) {
    if (!q.is_object() || !q.contains("trend")) continue;
    if (!fresh.contains(name) || !fresh[name].contains("trend"))
      throw InputError("this version computes no drift test of '" + name + "'");
    const nlohmann::json& f = fresh[name];
    if (q.contains("mean") && q["mean"].is_number()) {
      const double a = q["mean"].get<double>(), b = f["mean"].get<double>();
      const double se = q.contains("stderr") && q["stderr"].is_number() ? std::fabs(q["stderr"].get<double>()) : 0.0;
      if (!(std::fabs(a - b) <= 1e-6 * (std::fabs(a) + se)))
        throw InputError("'" + name + "': the time series gives the mean " + std::to_string(b) + ", the summary " +
                         std::to_string(a) + " (not the same run, or the file was cut)");
    }
    q["trend"] = f["trend"];
  }
  // In this version's order, of the quantities the stored summary has.
  for (const std::string& name : string_list(fresh["drifting"]))
    if (r.summary.contains(name) && r.summary[name].is_object() && r.summary[name].contains("trend")) r.after.push_back(name);
  r.summary["drifting"] = r.after;
  r.summary["drift_retest"] = {{"code_version", std::string(kGitVersion)},
                               {"previous_drifting", r.before},
                               {"rule", kDriftRule}};
  return r;
}

}  // namespace grains
