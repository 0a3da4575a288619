#pragma once
// grains plot: the paper's figures from a campaign store, drawn by gnuplot (Debian package
// gnuplot-nox, installed by scripts/setup.sh). The data and a gnuplot script are written to a
// scratch directory (or --data-dir, kept) and gnuplot renders PNG (pngcairo) or SVG by the
// output's extension.
//   mu_I         mu(I) per Sigma_yy with error bars; pink: dmu/dI|Sigma < 0, green: dphi/dI|gdot > 0
//                windows; grey: the hard-particle fit of Jop et al. 2006 (Fig. 1a,b)
//   phi_I        phi(I) per Sigma_yy with the same windows (Fig. 1c,d)
//   fixed_rate   phi(I) along lines of fixed gdot_d across Sigma_yy over faded fixed-Sigma_yy curves
//   flow_curves  Sigma_xy(gdot_d) and Sigma_yy(gdot_d): faded fixed-Sigma_yy data, reconstructed
//                fixed-phi contours (grey to black) and direct fixed-volume points (Fig. 1g,h)
//   histograms   P(Sigma_xy) of each fixed-volume state point with its one- and two-Gaussian fits
//   timeseries   Sigma_xy(strain) of each fixed-volume state point, stationary values dotted (Fig. 1f)
//   spacetime    a job's profile as a space-time map with its local-value histogram (Figs. 2a, 3a)
#include <string>
#include <vector>

#include "analysis/bistability.hpp"
#include "analysis/dataset.hpp"

namespace grains::analysis {

struct PlotOptions {
  std::string figure;             // one of plot_figures()
  std::string out;                // .png or .svg
  Selection selection;
  std::vector<double> phi_targets;  // flow_curves: reconstructed contours (empty: defaults);
                                    // histograms, timeseries: only state points at these phi
  double shear_rate = 0;            // histograms, timeseries: only state points at this rate (0: all)
  std::string job;                // spacetime: job id prefix (default: the first with profiles)
  std::string axis;               // spacetime: y or z (default: the job's first)
  std::vector<std::string> state_points;  // histograms, timeseries: only these (id prefixes)
  BistabilityOptions bistability;
  std::string data_dir;           // keep the data and script here ("" : a scratch directory, removed)
  std::string title;              // optional figure title
  // mu_I, phi_I, mu_J, phi_J, fixed_rate: the range of I (J) drawn (0: all), for the paper's
  // zoomed panels (Fig. 1b,d); the y range follows the points inside it.
  double x_min = 0, x_max = 0;
  // histograms: bins and axis in log10 of the quantity, the fits drawn as densities of log10 (for
  // states decades apart, e.g. an unjammed and a jammed one at fixed volume).
  bool log_x = false;
};

const std::vector<std::string>& plot_figures();

// Writes options.out; throws InputError for an unknown figure or format, missing data, or a
// missing or failing gnuplot (with its message).
void make_plot(campaign::Store& store, const PlotOptions& options);

}  // namespace grains::analysis
