#include "run/summary.hpp"

#include <stdexcept>

namespace grains {

const std::vector<double>& SeriesSet::get(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return values[k];
  throw std::logic_error("no series " + name);
}

SeriesSet measured_series(const std::vector<Sample>& samples) {
  SeriesSet s;
  auto add = [&](const std::string& name, auto get) {
    s.names.push_back(name);
    std::vector<double> v;
    v.reserve(samples.size());
    for (const Sample& x : samples) v.push_back(get(x));
    s.values.push_back(std::move(v));
  };
  add("sigma_xy", [](const Sample& x) { return x.contact.xy(); });
  add("sigma_yy", [](const Sample& x) { return x.contact.yy(); });
  add("sigma_xx", [](const Sample& x) { return x.contact.xx(); });
  add("sigma_zz", [](const Sample& x) { return x.contact.zz(); });
  add("pressure", [](const Sample& x) { return x.contact.pressure(); });
  add("kinetic_sigma_xy", [](const Sample& x) { return x.kinetic.xy(); });
  add("kinetic_sigma_yy", [](const Sample& x) { return x.kinetic.yy(); });
  add("total_sigma_xy", [](const Sample& x) { return x.contact.xy() + x.kinetic.xy(); });
  add("total_sigma_yy", [](const Sample& x) { return x.contact.yy() + x.kinetic.yy(); });
  add("phi", [](const Sample& x) { return x.phi; });
  add("z", [](const Sample& x) { return x.z.z; });
  add("z_without_rattlers", [](const Sample& x) { return x.z.z_without_rattlers; });
  add("rattler_fraction", [](const Sample& x) { return x.z.rattler_fraction; });
  add("kinetic_energy", [](const Sample& x) { return x.energy.translational; });
  add("rotational_energy", [](const Sample& x) { return x.energy.rotational; });
  add("shear_rate", [](const Sample& x) { return x.shear_rate; });
  return s;
}

nlohmann::json estimate_json(const BlockEstimate& e, double sample_strain) {
  return {{"mean", e.mean},
          {"stderr", e.stderr_},
          {"effective_samples", e.effective_samples},
          {"correlation_strain", e.inefficiency * sample_strain},
          {"converged", e.converged}};
}

nlohmann::json steady_state_json(const std::vector<Sample>& measured, double sample_strain) {
  const SeriesSet s = measured_series(measured);
  nlohmann::json out = nlohmann::json::object();
  for (std::size_t k = 0; k < s.names.size(); ++k)
    out[s.names[k]] = estimate_json(block_average(s.values[k]), sample_strain);
  out["mu"] = estimate_json(ratio_block_average(s.get("sigma_xy"), s.get("sigma_yy")), sample_strain);
  out["total_mu"] = estimate_json(ratio_block_average(s.get("total_sigma_xy"), s.get("total_sigma_yy")), sample_strain);
  return out;
}

}  // namespace grains
