#pragma once
// The gnuplot plumbing the figures of grains plot share: a Figure (its data files, its script,
// rendering by gnuplot into PNG or SVG), number formatting, the colour ramps and the columns of
// a constitutive curve's data file. Internal to analysis/plot/.
#include <sstream>
#include <string>
#include <vector>

#include "analysis/constitutive.hpp"
#include "analysis/plot.hpp"

namespace grains::analysis::figures {

std::string num(double v);               // full precision; "NaN" for a non-finite value
double e0(double e);                     // an error bar, 0 where unknown
// Blue (k = 0) to red (k = n - 1), as the paper colours its Sigma_yy curves; fade mixes with white.
std::string ramp(std::size_t k, std::size_t n, double fade = 0.0);
std::string grey(std::size_t k, std::size_t n);    // light grey to black
std::string distinct(std::size_t k);               // eight distinct colours, cycled
std::string purple(std::size_t k, std::size_t n);  // the fixed-rate lines
std::string quote(const std::string& s);           // a gnuplot single-quoted string
std::string sigma_label(double sigma_yy);          // "Σ_{yy} = ..."
// How many realisations a curve's points average, for its key entry: "n = 3", or "n = 1–3" where
// they differ; "" for no points.
std::string realisations_note(const std::vector<StatePoint>& pts);

// Columns: the rate number (I, or J for a wet campaign), mu, phi, shear rate, Sigma_xy, Sigma_yy
// with their errors.
std::string curve_table(const std::vector<StatePoint>& pts, RateNumber x = RateNumber::I);

// One figure: data files and a gnuplot script in a scratch directory (or PlotOptions::data_dir,
// kept), rendered to PlotOptions::out by render(). A failing gnuplot keeps the directory and
// throws InputError with gnuplot's message.
class Figure {
 public:
  explicit Figure(const PlotOptions& o);
  ~Figure();
  Figure(const Figure&) = delete;
  Figure& operator=(const Figure&) = delete;
  // A data file in the figure's directory; returns its path (quoted for gnuplot).
  std::string data(const std::string& name, const std::string& content);
  std::ostringstream& script() { return script_; }
  void render();

 private:
  const PlotOptions& opt_;
  std::string terminal_, dir_;
  bool scratch_ = false, keep_ = false;
  std::ostringstream script_;
};

}  // namespace grains::analysis::figures
