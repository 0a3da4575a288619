#include "analysis/plot.hpp"

#include "analysis/plot/figures.hpp"
#include "core/error.hpp"

namespace grains::analysis {

const std::vector<std::string>& plot_figures() {
  static const std::vector<std::string> f = {"mu_I",       "phi_I",      "mu_J",       "phi_J",    "fixed_rate",
                                             "flow_curves", "histograms", "timeseries", "spacetime"};
  return f;
}

void make_plot(campaign::Store& store, const PlotOptions& o) {
  if (o.figure == "mu_I") figures::constitutive(store, o, true, RateNumber::I);
  else if (o.figure == "phi_I") figures::constitutive(store, o, false, RateNumber::I);
  else if (o.figure == "mu_J") figures::constitutive(store, o, true, RateNumber::J);
  else if (o.figure == "phi_J") figures::constitutive(store, o, false, RateNumber::J);
  else if (o.figure == "fixed_rate") figures::fixed_rate(store, o);
  else if (o.figure == "flow_curves") figures::flow_curves(store, o);
  else if (o.figure == "histograms") figures::histograms(store, o);
  else if (o.figure == "timeseries") figures::timeseries(store, o);
  else if (o.figure == "spacetime") figures::spacetime(store, o);
  else {
    std::string list;
    for (const std::string& n : plot_figures()) list += (list.empty() ? "" : ", ") + n;
    throw InputError("unknown figure '" + o.figure + "'; allowed: " + list);
  }
}

}  // namespace grains::analysis
