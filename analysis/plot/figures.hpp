#pragma once
// The figures of grains plot (analysis/plot.hpp lists them), one function each; make_plot
// dispatches on PlotOptions::figure.
//   curves.cpp         mu_I, phi_I, mu_J, phi_J, fixed_rate, flow_curves (with the slope windows)
//   distributions.cpp  histograms and timeseries (the fixed-volume bistability, Fig. 1f; the held
//                      Sigma_yy of a fixed-stress run, Fig. 1e), spacetime (banding)
//   gnuplot.hpp        the Figure they draw on, colours, number formats
#include "analysis/constitutive.hpp"
#include "analysis/dataset.hpp"
#include "analysis/plot.hpp"
#include "campaign/store.hpp"

namespace grains::analysis::figures {

// mu (mu = true) or phi against I (dry) or J (wet), per Sigma_yy, with the pink and green windows.
void constitutive(campaign::Store& store, const PlotOptions& o, bool mu, RateNumber x);
void fixed_rate(campaign::Store& store, const PlotOptions& o);
void flow_curves(campaign::Store& store, const PlotOptions& o);
void timeseries(campaign::Store& store, const PlotOptions& o);
void histograms(campaign::Store& store, const PlotOptions& o);
void spacetime(campaign::Store& store, const PlotOptions& o);

}  // namespace grains::analysis::figures
