#include "run/summary.hpp"

#include <cmath>
#include <stdexcept>

#include "stats/trend.hpp"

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

}  // namespace grains
