#include "analysis/plot.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <numbers>
#include <sstream>

#include "analysis/banding.hpp"
#include "analysis/reconstruction.hpp"
#include "analysis/slopes.hpp"
#include "core/error.hpp"

namespace grains::analysis {

namespace fs = std::filesystem;

const std::vector<std::string>& plot_figures() {
  static const std::vector<std::string> f = {"mu_I",       "phi_I",      "mu_J",       "phi_J",    "fixed_rate",
                                             "flow_curves", "histograms", "timeseries", "spacetime"};
  return f;
}

namespace {

std::string num(double v) {
  if (!std::isfinite(v)) return "NaN";
  std::ostringstream o;
  o << std::setprecision(10) << v;
  return o.str();
}
double e0(double e) { return std::isfinite(e) ? e : 0.0; }

// Blue (t = 0) to red (t = 1), as the paper colours its Sigma_yy curves; faded mixes with white.
std::string ramp(std::size_t k, std::size_t n, double fade = 0.0) {
  const double t = n > 1 ? static_cast<double>(k) / (n - 1) : 0.0;
  double r = t, g = 0.15, b = 1 - t;
  r = r + (1 - r) * fade;
  g = g + (1 - g) * fade;
  b = b + (1 - b) * fade;
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(255 * r), static_cast<int>(255 * g), static_cast<int>(255 * b));
  return buf;
}
std::string grey(std::size_t k, std::size_t n) {  // light grey to black
  const double t = n > 1 ? static_cast<double>(k) / (n - 1) : 1.0;
  const int v = static_cast<int>(170 * (1 - t));
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", v, v, v);
  return buf;
}
std::string distinct(std::size_t k) {
  static const char* c[] = {"#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  return c[k % 8];
}
std::string purple(std::size_t k, std::size_t n) {
  const double t = n > 1 ? static_cast<double>(k) / (n - 1) : 0.0;
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(90 + 110 * t), static_cast<int>(20 + 80 * t),
                static_cast<int>(140 + 90 * t));
  return buf;
}
std::string quote(const std::string& s) {  // a gnuplot single-quoted string
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("''") : std::string(1, c);
  return o + "'";
}

class Figure {
 public:
  Figure(const PlotOptions& o) : opt_(o) {
    const std::string ext = fs::path(o.out).extension().string();
    if (ext == ".png") terminal_ = "set terminal pngcairo size 1100,760 enhanced font 'Sans,12'";
    else if (ext == ".svg") terminal_ = "set terminal svg size 1100,760 enhanced font 'Sans,12' background rgb 'white'";
    else throw InputError("plot --out " + o.out + ": unknown image format '" + ext + "'; allowed: .png, .svg");
    if (o.data_dir.empty()) {
      std::string tmpl = (fs::temp_directory_path() / "grains-plot-XXXXXX").string();
      if (!::mkdtemp(tmpl.data())) throw InputError("cannot make a scratch directory in " + fs::temp_directory_path().string());
      dir_ = tmpl;
      scratch_ = true;
    } else {
      dir_ = o.data_dir;
      fs::create_directories(dir_);
    }
  }
  ~Figure() {
    if (scratch_ && !keep_) {
      std::error_code ec;
      fs::remove_all(dir_, ec);
    }
  }
  // A data file in the figure's directory; returns its path (quoted for gnuplot).
  std::string data(const std::string& name, const std::string& content) {
    const std::string path = (fs::path(dir_) / name).string();
    std::ofstream f(path);
    f << content;
    if (!f) throw InputError("cannot write " + path);
    return quote(fs::absolute(path).string());
  }
  std::ostringstream& script() { return script_; }

  void render() {
    fs::path out = fs::absolute(opt_.out);
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    std::ostringstream full;
    full << terminal_ << "\nset output " << quote(out.string()) << "\nset datafile missing 'NaN'\nset grid lc rgb '#dddddd'\n";
    if (!opt_.title.empty()) full << "set label 999 " << quote(opt_.title) << " at screen 0.5, screen 0.985 center\n";
    full << script_.str() << "\nunset output\n";
    const std::string script_path = (fs::path(dir_) / "figure.gp").string();
    std::ofstream(script_path) << full.str();
    if (std::system("command -v gnuplot > /dev/null 2>&1") != 0)
      throw InputError("gnuplot is not installed (scripts/setup.sh installs it: apt-get install gnuplot-nox)");
    fs::remove(out);
    const std::string log = (fs::path(dir_) / "gnuplot.log").string();
    const int rc = std::system(("gnuplot " + quote(script_path) + " > " + quote(log) + " 2>&1").c_str());
    std::ifstream lf(log);
    std::stringstream text;
    text << lf.rdbuf();
    if (rc != 0 || !fs::exists(out) || fs::file_size(out) == 0) {
      keep_ = true;
      throw InputError("gnuplot failed on " + script_path + " (kept with its data):\n" + text.str());
    }
  }

 private:
  const PlotOptions& opt_;
  std::string terminal_, dir_;
  bool scratch_ = false, keep_ = false;
  std::ostringstream script_;
};

std::string sigma_label(double s) {
  std::ostringstream o;
  o << "Σ_{yy} = " << std::setprecision(3) << s;
  return o.str();
}

// Columns: the rate number (I, or J for a wet campaign), mu, phi, shear rate, Sigma_xy, Sigma_yy
// with their errors.
std::string curve_table(const std::vector<StatePoint>& pts, RateNumber x = RateNumber::I) {
  std::ostringstream o;
  o << "# " << rate_number_name(x) << ' ' << rate_number_name(x)
    << "_err mu mu_err phi phi_err shear_rate shear_rate_err sigma_xy sigma_xy_err sigma_yy sigma_yy_err\n";
  for (const StatePoint& p : pts)
    o << num(rate_of(p, x).mean) << ' ' << num(e0(rate_of(p, x).stderr_)) << ' ' << num(p.mu.mean) << ' '
      << num(e0(p.mu.stderr_)) << ' ' << num(p.phi.mean) << ' ' << num(e0(p.phi.stderr_)) << ' '
      << num(p.shear_rate.mean > 0 ? p.shear_rate.mean : p.set_shear_rate) << ' ' << num(e0(p.shear_rate.stderr_)) << ' '
      << num(p.sigma_xy.mean) << ' ' << num(e0(p.sigma_xy.stderr_)) << ' ' << num(p.sigma_yy.mean) << ' '
      << num(e0(p.sigma_yy.stderr_)) << '\n';
  return o.str();
}

std::vector<FixedStressCurve> require_curves(campaign::Store& store, const PlotOptions& o) {
  const std::vector<FixedStressCurve> curves = fixed_stress_curves(load_state_points(store, o.selection));
  if (curves.empty())
    throw InputError("figure " + o.figure + " needs fixed_normal_stress state points; " + store.path() + " has none");
  return curves;
}

// Shaded windows: pink dmu/dI|Sigma < 0, green dphi/dI|gdot > 0, with their significance: a
// window with at least one interval whose slope is beyond 2 standard errors is shaded solid
// and labelled "k/n sig." at its foot; one with none is a pale outline labelled "n.s." (not significant).
// Windows of different curves may overlap: a label goes one row up from any label it would
// cover (centres within 0.15 decade).
void shade_windows(Figure& f, const SlopeAnalysis& a) {
  int id = 1, label = 1;
  std::vector<std::pair<double, int>> placed;  // log10 of a label's centre, its row
  for (const Window& w : a.windows) {
    const bool pink = (w.derivative == "dmu_dI" || w.derivative == "dmu_dJ") && w.family == "sigma_yy" && w.sign < 0;
    const bool green = (w.derivative == "dphi_dI" || w.derivative == "dphi_dJ") && w.family == "shear_rate" && w.sign > 0;
    if (!pink && !green) continue;
    const bool significant = w.significant_intervals > 0;
    const char* colour = pink ? "#ffb6c1" : "#98fb98";
    f.script() << "set object " << id++ << " rect from first " << num(w.x_lo) << ", graph 0 to first " << num(w.x_hi)
               << ", graph 1 behind fc rgb '" << colour << "' fs transparent solid " << (significant ? "0.45 noborder" : "0.12 border lc rgb '" + std::string(colour) + "' dt 2")
               << "\n";
    std::ostringstream t;
    if (significant)
      t << w.significant_intervals << "/" << w.intervals << " sig.";
    else
      t << "n.s.";
    const double centre = std::sqrt(w.x_lo * w.x_hi);
    int row = 0;
    while (std::any_of(placed.begin(), placed.end(), [&](const std::pair<double, int>& p) {
      return p.second == row && std::fabs(p.first - std::log10(centre)) < 0.15;
    }))
      ++row;
    placed.emplace_back(std::log10(centre), row);
    f.script() << "set label " << label++ << " '" << t.str() << "' at first " << num(centre) << ", graph "
               << num(0.03 + 0.045 * row) << " center font ',9' tc rgb '" << (pink ? "#c71585" : "#228b22") << "'\n";
  }
}

// The x range of a constitutive figure (Fig. 1b,d: the zoomed panels).
void set_x_range(Figure& f, const PlotOptions& o) {
  if (o.x_min > 0 || o.x_max > 0)
    f.script() << "set xrange [" << (o.x_min > 0 ? num(o.x_min) : std::string("*")) << ":"
               << (o.x_max > 0 ? num(o.x_max) : std::string("*")) << "]\n";
}

// mu or phi against I (dry) or J (wet: the viscous number; figures mu_J, phi_J).
void figure_constitutive(campaign::Store& store, const PlotOptions& o, bool mu, RateNumber x = RateNumber::I) {
  const std::vector<StatePoint> points = load_state_points(store, o.selection);
  const std::vector<FixedStressCurve> curves = require_curves(store, o);
  if (x == RateNumber::J && rate_number_of(points) != RateNumber::J)
    throw InputError("figure " + o.figure + " needs wet (lubricated) fixed_normal_stress runs, whose summaries give the "
                     "viscous number J; " + store.path() + " has dry ones (figures mu_I, phi_I)");
  const SlopeAnalysis slopes = analyse_slopes(curves, fixed_rate_lines(points), x);
  const std::string X = rate_number_name(x);
  Figure f(o);
  f.script() << "set logscale x\nset format x '10^{%L}'\nset xlabel '" << X << "'\nset ylabel '" << (mu ? "μ" : "φ")
             << "'\n"
             // mu rises with I (the top left is free); phi falls with I and its curves fill the top
             // right, so its key goes to the bottom left, above the windows' labels at the foot.
             << "set key " << (mu ? "left top" : "at graph 0.02, graph 0.08 left bottom") << " box opaque\n";
  set_x_range(f, o);
  shade_windows(f, slopes);
  std::ostringstream plot;
  plot << "plot ";
  if (mu && x == RateNumber::I) {
    // Jop, Forterre & Pouliquen 2006 (glass beads): a shape reference.
    const double d = std::numbers::pi / 180;
    f.script() << "mu1 = " << num(std::tan(20.9 * d)) << "; mu2 = " << num(std::tan(32.76 * d)) << "; I0 = 0.279\n"
               << "jop(x) = mu1 + (mu2 - mu1) / (1 + I0 / x)\n";
    plot << "jop(x) with lines lw 8 lc rgb '#d0d0d0' title 'Jop et al. 2006', ";
  }
  if (!mu) {
    // Boyer, Guazzelli & Pouliquen 2011: phi = phi_c / (1 + X^(1/2)), phi_c = 0.585 (their
    // suspension; the same form against I for the dry curves, as the paper's Fig. 1c): a shape
    // reference.
    f.script() << "phic = 0.585\nboyer(x) = phic / (1 + sqrt(x))\n";
    plot << "boyer(x) with lines lw 8 lc rgb '#d0d0d0' title 'Boyer et al. 2011 (φ_c = 0.585)', ";
  }
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const std::string file = f.data("curve_" + std::to_string(k) + ".dat", curve_table(curves[k].points, x));
    plot << (k ? ", " : "") << file << (mu ? " using 1:3:2:4" : " using 1:5:2:6") << " with xyerrorlines pt 7 ps 1.1 lw 2 lc rgb '"
         << ramp(k, curves.size()) << "' title '" << sigma_label(curves[k].sigma_yy) << "'";
  }
  f.script() << "set title '" << (mu ? "μ(" : "φ(") << X << ") at fixed Σ_{yy}; pink: ∂μ/∂" << X
             << "|_{Σyy} < 0, green: ∂φ/∂" << X << "|_{γ̇} > 0'\n"
             << plot.str() << "\n";
  f.render();
}

void figure_fixed_rate(campaign::Store& store, const PlotOptions& o) {
  const std::vector<StatePoint> points = load_state_points(store, o.selection);
  const std::vector<FixedStressCurve> curves = require_curves(store, o);
  std::vector<FixedRateLine> lines;
  for (const FixedRateLine& l : fixed_rate_lines(points))
    if (l.points.size() >= 2) lines.push_back(l);
  if (lines.empty())
    throw InputError("figure fixed_rate needs one shear rate at two or more sigma_yy; " + store.path() + " has none");
  // A wet campaign: against J (lines of fixed gdot at one viscosity are lines of fixed gdot_w).
  const RateNumber x = rate_number_of(points);
  const std::string X = rate_number_name(x);
  const SlopeAnalysis slopes = analyse_slopes(curves, fixed_rate_lines(points), x);
  Figure f(o);
  f.script() << "set logscale x\nset format x '10^{%L}'\nset xlabel '" << X
             << "'\nset ylabel 'φ'\n"
             // phi falls with the rate number: the bottom left is free (columns as long as the
             // list of curves), above the windows' labels at the foot.
             << "set key at graph 0.02, graph 0.08 left bottom maxrows " << std::max<std::size_t>(curves.size(), 1) << " box opaque\n"
             << "set title 'φ(" << X << ") at fixed γ̇_d across Σ_{yy} (purple) over the fixed-Σ_{yy} curves (faded)'\n";
  set_x_range(f, o);
  shade_windows(f, slopes);
  std::ostringstream plot;
  plot << "plot ";
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const std::string file = f.data("curve_" + std::to_string(k) + ".dat", curve_table(curves[k].points, x));
    plot << (k ? ", " : "") << file << " using 1:5 with linespoints pt 6 lw 2 lc rgb '" << ramp(k, curves.size(), 0.6)
         << "' title '" << sigma_label(curves[k].sigma_yy) << "'";
  }
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::string file = f.data("rate_" + std::to_string(k) + ".dat", curve_table(lines[k].points, x));
    std::ostringstream t;
    t << "γ̇_d = " << std::setprecision(3) << lines[k].shear_rate;
    plot << ", " << file << " using 1:5:2:6 with xyerrorlines pt 5 lw 3 lc rgb '" << purple(k, lines.size()) << "' title '"
         << t.str() << "'";
  }
  f.script() << plot.str() << "\n";
  f.render();
}

void figure_flow_curves(campaign::Store& store, const PlotOptions& o) {
  const std::vector<StatePoint> points = load_state_points(store, o.selection);
  const std::vector<FixedStressCurve> curves = require_curves(store, o);
  if (curves.size() < 2) throw InputError("figure flow_curves needs fixed_normal_stress data at two or more sigma_yy");
  const std::vector<double> targets = o.phi_targets.empty() ? default_phi_targets(curves) : o.phi_targets;
  const std::vector<FixedVolumeCurve> rec = reconstruct_fixed_volume(curves, targets);
  // Direct fixed-volume points grouped by phi.
  std::vector<std::pair<double, std::vector<StatePoint>>> direct;
  for (const StatePoint& p : points) {
    if (p.protocol != "fixed_volume") continue;
    auto it = std::find_if(direct.begin(), direct.end(), [&](const auto& d) { return std::fabs(d.first - p.set_phi) < 1e-9; });
    if (it == direct.end()) {
      direct.push_back({p.set_phi, {}});
      it = direct.end() - 1;
    }
    it->second.push_back(p);
  }
  for (auto& d : direct)
    std::sort(d.second.begin(), d.second.end(),
              [](const StatePoint& a, const StatePoint& b) { return a.set_shear_rate < b.set_shear_rate; });
  std::sort(direct.begin(), direct.end(), [](const auto& a, const auto& b) { return a.first < b.first; });

  Figure f(o);
  std::vector<std::string> curve_files, rec_files, direct_files;
  for (std::size_t k = 0; k < curves.size(); ++k)
    curve_files.push_back(f.data("curve_" + std::to_string(k) + ".dat", curve_table(curves[k].points)));
  for (std::size_t k = 0; k < rec.size(); ++k) {
    std::ostringstream t;
    t << "# shear_rate shear_rate_err sigma_xy sigma_xy_err sigma_yy sigma_yy_err set_sigma_yy (phi " << rec[k].phi << ")\n";
    for (const ReconstructedPoint& p : rec[k].points)
      t << num(p.shear_rate.mean) << ' ' << num(e0(p.shear_rate.stderr_)) << ' ' << num(p.sigma_xy.mean) << ' '
        << num(e0(p.sigma_xy.stderr_)) << ' ' << num(p.sigma_yy.mean) << ' ' << num(e0(p.sigma_yy.stderr_)) << ' '
        << num(p.set_sigma_yy) << '\n';
    rec_files.push_back(f.data("reconstructed_" + std::to_string(k) + ".dat", t.str()));
  }
  for (std::size_t k = 0; k < direct.size(); ++k) direct_files.push_back(f.data("direct_" + std::to_string(k) + ".dat", curve_table(direct[k].second)));

  std::ostringstream& s = f.script();
  // Two panels over one shared key (the left panel's entries) in the bottom strip.
  s << "set multiplot title 'Fixed-volume flow curves: faded = fixed Σ_{yy} data, grey to black = reconstructed at fixed φ, "
       "colour = direct fixed-V runs'\n"
    << "set logscale xy\nset format x '10^{%L}'\nset format y '10^{%L}'\nset xlabel 'γ̇_d'\n";
  for (int panel = 0; panel < 2; ++panel) {
    const bool xy = panel == 0;
    s << "set origin " << (xy ? "0" : "0.5") << ", 0.3\nset size 0.5, 0.65\n";
    if (xy) s << "set key at screen 0.03, 0.25 left top horizontal maxcols 4 font ',9' samplen 2 spacing 1.1\n";
    else s << "unset key\n";
    s << "set ylabel '" << (xy ? "Σ_{xy}" : "Σ_{yy}") << "'\nplot ";
    const char* ycol = xy ? "9" : "11";
    for (std::size_t k = 0; k < curves.size(); ++k)
      s << (k ? ", " : "") << curve_files[k] << " using 7:" << ycol << " with lines lw 3 lc rgb '" << ramp(k, curves.size(), 0.65)
        << "' title '" << sigma_label(curves[k].sigma_yy) << "'";
    for (std::size_t k = 0; k < rec.size(); ++k) {
      if (rec[k].points.empty()) continue;
      std::ostringstream t;
      t << "φ = " << rec[k].phi << " (reconstructed)";
      s << ", " << rec_files[k] << " using 1:" << (xy ? "3:2:4" : "5:2:6") << " with xyerrorlines pt 7 ps 0.8 lw 2 lc rgb '"
        << grey(k, rec.size()) << "' title '" << t.str() << "'";
    }
    for (std::size_t k = 0; k < direct.size(); ++k) {
      std::ostringstream t;
      t << "φ = " << direct[k].first << " (fixed V)";
      s << ", " << direct_files[k] << " using 7:" << (xy ? "9:8:10" : "11:8:12") << " with xyerrorlines pt 9 ps 1.6 lw 2 dt 2 lc rgb '"
        << distinct(k) << "' title '" << t.str() << "'";
    }
    s << "\n";
  }
  s << "unset multiplot\n";
  f.render();
}

// A fitted component's density at x; with log_x, the density of u = log10(value) at x = u:
// p(10^u) 10^u ln 10.
std::string gaussian_expr(const GaussianComponent& c, bool log_x = false) {
  const std::string v = log_x ? "(10**x)" : "x";
  std::ostringstream o;
  o << "(" << num(c.weight) << "/(" << num(c.sigma) << "*sqrt(2*pi))*exp(-(" << v << "-(" << num(c.mean) << "))**2/(2*"
    << num(c.sigma) << "**2))" << (log_x ? "*(10**x)*log(10)" : "") << ")";
  return o.str();
}

// h: of the values, or with log_x of their log10 (the fits are of the values either way).
void plot_histogram_panel(Figure& f, const std::string& name, const Histogram& h, const PeakAnalysis& a,
                          const std::string& xlabel, const std::string& title, const std::vector<double>& marks,
                          bool log_x = false) {
  std::ostringstream d;
  d << "# centre density\n";
  for (std::size_t k = 0; k < h.counts.size(); ++k) d << num(0.5 * (h.edges[k] + h.edges[k + 1])) << ' ' << num(h.density[k]) << '\n';
  const std::string file = f.data(name + ".dat", d.str());
  std::string one = gaussian_expr(a.one.components[0], log_x);
  std::string two = gaussian_expr(a.two.components[0], log_x) + "+" + gaussian_expr(a.two.components[1], log_x);
  std::ostringstream& s = f.script();
  s << "unset arrow\nset xlabel '" << xlabel << (log_x ? " (log scale)" : "") << "'\nset ylabel '" << (log_x ? "P(log_{10})" : "P")
    << "'\nset title " << quote(title) << " font ',10'\n"
    << (log_x ? "set xtics 1\nset format x '10^{%.0f}'\nset xtics norotate\n" : "set format x '%.2g'\nset xtics rotate by 30 right\n")
    << "set style fill transparent solid 0.4 noborder\nset boxwidth " << num(h.edges[1] - h.edges[0]) << " absolute\n";
  const auto at = [log_x](double v) { return log_x ? std::log10(v) : v; };
  int id = 10;
  for (double p : a.peaks)
    if (!log_x || p > 0)
      s << "set arrow " << id++ << " from " << num(at(p)) << ", graph 0 to " << num(at(p)) << ", graph 1 nohead lc rgb '#444444' dt 3\n";
  for (double m : marks)
    if (std::isfinite(m) && (!log_x || m > 0))
      s << "set arrow " << id++ << " from " << num(at(m)) << ", graph 0 to " << num(at(m)) << ", graph 1 nohead lc rgb 'black' dt 2 lw 2\n";
  // The y range follows the bars: a narrow fitted component (a state near Sigma_xy = 0 on a linear
  // axis) peaks far above them and is clipped, rather than flattening the histogram.
  const double top = h.density.empty() ? 0.0 : *std::max_element(h.density.begin(), h.density.end());
  s << "set samples 400\nplot []" << (top > 0 ? "[0:" + num(1.25 * top) + "]" : std::string("[]")) << " " << file
    << " using 1:2 with boxes lc rgb '#7f9fbf' title 'histogram', " << one
    << " with lines lw 2 dt 2 lc rgb '#ff7f0e' title '1 Gaussian" << (a.chosen_components == 1 ? " (chosen)" : "") << "', " << two
    << " with lines lw 2 lc rgb '#d62728' title '2 Gaussians" << (a.chosen_components == 2 ? " (chosen)" : "") << "'\n";
}

// The bistability results the histograms and timeseries figures draw, filtered by the options.
std::vector<BistabilityResult> chosen_results(campaign::Store& store, const PlotOptions& o) {
  // The points the options choose, before any series is read (a store may keep series only for
  // some of them).
  BistabilityOptions bo = o.bistability;
  bo.include = [&o](const StatePoint& p) {
    if (o.shear_rate > 0 && std::fabs(p.set_shear_rate - o.shear_rate) > 1e-6 * o.shear_rate) return false;
    if (!o.phi_targets.empty() && std::none_of(o.phi_targets.begin(), o.phi_targets.end(),
                                               [&](double phi) { return std::fabs(phi - p.set_phi) < 1e-9; }))
      return false;
    if (!o.state_points.empty() &&
        std::none_of(o.state_points.begin(), o.state_points.end(),
                     [&](const std::string& id) { return p.state_point_id.rfind(id, 0) == 0; }))
      return false;
    return true;
  };
  std::vector<BistabilityResult> results = analyse_bistability(store, o.selection, bo);
  if (results.empty()) throw InputError("figure " + o.figure + ": no state point matches --phi, --shear-rate and --state-point");
  if (results.size() > 12)
    throw InputError("figure " + o.figure + ": " + std::to_string(results.size()) +
                     " state points are too many for one figure (at most 12); choose with --phi, --shear-rate, "
                     "--state-point or --campaign");
  std::sort(results.begin(), results.end(), [](const BistabilityResult& a, const BistabilityResult& b) {
    return a.point.set_shear_rate != b.point.set_shear_rate ? a.point.set_shear_rate < b.point.set_shear_rate
                                                            : a.point.set_phi < b.point.set_phi;
  });
  return results;
}

std::string point_label(const StatePoint& p) {
  std::ostringstream t;
  std::string protocol = p.protocol;
  std::replace(protocol.begin(), protocol.end(), '_', ' ');
  if (p.protocol == "fixed_normal_stress")  // its phi is only where it started
    t << "fixed Σ_{yy} = " << p.set_sigma_yy << ", γ̇_d = " << p.set_shear_rate;
  else if (p.protocol == "fixed_shear_stress")
    t << "fixed Σ_{xy} = " << p.set_sigma_xy << ", φ = " << p.set_phi;
  else
    t << protocol << " φ = " << p.set_phi << ", γ̇_d = " << p.set_shear_rate;
  return t.str();
}

// A time-series column as gnuplot (enhanced) writes it.
std::string quantity_label(const std::string& q) {
  if (q == "sigma_xy") return "Σ_{xy}";
  if (q == "sigma_yy") return "Σ_{yy}";
  if (q == "phi") return "φ";
  if (q == "shear_rate") return "γ̇_d";
  return q;
}

std::string protocol_phrase(const std::string& protocol) {
  if (protocol == "fixed_normal_stress") return "at fixed Σ_{yy}";
  if (protocol == "fixed_shear_stress") return "at fixed Σ_{xy}";
  return "at fixed volume";
}

void figure_timeseries(campaign::Store& store, const PlotOptions& o) {
  const std::vector<BistabilityResult> results = chosen_results(store, o);
  Figure f(o);
  std::ostringstream& s = f.script();
  const std::string q = quantity_label(o.bistability.quantity);
  // Fig. 1e: the held stress of a fixed-stress run, on a linear scale with its set point;
  // Fig. 1f: Sigma_xy at fixed volume, on a log scale (its two branches differ by decades).
  const std::string& protocol = results[0].point.protocol;
  const bool held = (protocol == "fixed_normal_stress" && o.bistability.quantity == "sigma_yy") ||
                    (protocol == "fixed_shear_stress" && o.bistability.quantity == "sigma_xy");
  s << "set xlabel 'strain γ̇t (measured window, realisations one after another)'\nset ylabel '" << q << "'\n"
    << (held ? "" : "set logscale y\nset format y '10^{%L}'\n") << "set key below font ',10'\n"
    << "set title '" << q << " " << protocol_phrase(protocol) << ", every "
    << num(job_sample_strain(store, results[0].point.job_ids[0]))
    << " strain; dotted: stationary values (maxima of the chosen fit)" << (held ? "; dashed: set point" : "") << "'\n";
  std::ostringstream plot;
  plot << "plot ";
  int arrow = 1;
  for (std::size_t k = 0; held && k < results.size(); ++k) {
    const StatePoint& p = results[k].point;
    const double sp = protocol == "fixed_normal_stress" ? p.set_sigma_yy : p.set_sigma_xy;
    if (sp > 0)
      s << "set arrow " << arrow++ << " from graph 0, first " << num(sp) << " to graph 1, first " << num(sp)
        << " nohead dt 2 lw 2 lc rgb 'black'\n";
  }
  for (std::size_t k = 0; k < results.size(); ++k) {
    const BistabilityResult& r = results[k];
    const double ds = job_sample_strain(store, r.point.job_ids[0]);
    std::ostringstream d;
    d << "# strain " << r.quantity << "\n";
    for (std::size_t t = 0; t < r.series.size(); ++t) d << num(ds * (t + 1)) << ' ' << num(r.series[t]) << '\n';
    const std::string file = f.data("series_" + std::to_string(k) + ".dat", d.str());
    for (double p : r.fit.peaks)
      s << "set arrow " << arrow++ << " from graph 0, first " << num(p) << " to graph 1, first " << num(p) << " nohead dt 3 lw 2 lc rgb '"
        << distinct(k) << "'\n";
    plot << (k ? ", " : "") << file << " using 1:2 with lines lw 1.5 lc rgb '" << distinct(k) << "' title '" << point_label(r.point)
         << " (" << r.fit.peaks.size() << (r.fit.peaks.size() == 1 ? " peak" : " peaks") << ")'";
  }
  s << plot.str() << "\n";
  f.render();
}

void figure_histograms(campaign::Store& store, const PlotOptions& o) {
  const std::vector<BistabilityResult> results = chosen_results(store, o);
  Figure f(o);
  const int cols = results.size() <= 1 ? 1 : (results.size() <= 4 ? 2 : 3);
  const int rows = static_cast<int>((results.size() + cols - 1) / cols);
  f.script() << "set multiplot layout " << rows << "," << cols << " title 'P("
             << quantity_label(o.bistability.quantity) << ") with one- and two-Gaussian fits (dotted: stationary values)'\nset key top right font ',9'\n"
             << "set format y ''\n";
  for (std::size_t k = 0; k < results.size(); ++k) {
    const BistabilityResult& r = results[k];
    std::ostringstream t;
    t << point_label(r.point) << ": " << r.fit.peaks.size() << (r.fit.peaks.size() == 1 ? " peak" : " peaks");
    std::string q = r.quantity;
    std::replace(q.begin(), q.end(), '_', ' ');
    Histogram h = r.histogram;
    if (o.log_x) {
      std::vector<double> u;
      for (double v : r.series)
        if (v > 0) u.push_back(std::log10(v));
      if (u.size() < 2)
        throw InputError("--log-x: " + point_label(r.point) + " has fewer than two positive " + r.quantity +
                         " samples (draw it without --log-x)");
      h = make_histogram(u);
      // The density is of all samples: those <= 0 are counted, not drawn.
      const double kept = static_cast<double>(u.size()) / static_cast<double>(r.series.size());
      for (double& d : h.density) d *= kept;
      if (u.size() < r.series.size()) t << " (" << r.series.size() - u.size() << " samples <= 0 not drawn)";
    }
    plot_histogram_panel(f, "hist_" + std::to_string(k), h, r.fit, r.quantity == "sigma_xy" ? "Σ_{xy}" : q, t.str(), {},
                         o.log_x);
  }
  f.script() << "unset multiplot\n";
  f.render();
}

void figure_spacetime(campaign::Store& store, const PlotOptions& o) {
  std::vector<BandingResult> all = analyse_banding(store, o.selection, o.job);
  if (!o.axis.empty()) {
    std::erase_if(all, [&](const BandingResult& r) { return r.axis != o.axis; });
    if (all.empty()) throw InputError("no " + o.axis + " profiles" + (o.job.empty() ? "" : " for job " + o.job) + " in " + store.path());
  }
  const BandingResult& r = all.front();
  const ProfileSeries& s = r.series;
  // A regular grid for 'with image': samples on multiples of their median spacing, slabs at the
  // centres of their time-averaged positions (L_y moves a little under fixed normal stress).
  if (s.samples() < 2) throw InputError("job " + r.job_id + ": fewer than two profile samples");
  std::vector<double> gaps;
  for (std::size_t t = 1; t < s.samples(); ++t) gaps.push_back(s.strain[t] - s.strain[t - 1]);
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  const double ds = gaps[gaps.size() / 2];
  std::vector<double> centre(s.bins, 0.0);
  for (std::size_t t = 0; t < s.samples(); ++t)
    for (int b = 0; b < s.bins; ++b) centre[b] += s.position[t * s.bins + b] / s.samples();
  std::ostringstream d;
  d << "# strain position value (" << r.quantity << ", " << r.axis << " slabs, job " << r.job_id << ")\n";
  for (std::size_t t = 0; t < s.samples(); ++t) {
    for (int b = 0; b < s.bins; ++b)
      d << num(ds * std::round(s.strain[t] / ds)) << ' ' << num(centre[b]) << ' ' << num(s.values[t * s.bins + b]) << '\n';
    d << '\n';
  }
  Figure f(o);
  const std::string file = f.data("spacetime.dat", d.str());
  const bool y = r.axis == "y";
  const std::string qlabel = y ? "local I" : "local Σ_{xy}";
  std::ostringstream& sc = f.script();
  sc << "set multiplot title 'job " << r.job_id.substr(0, 12) << ": " << qlabel << " across " << r.axis
     << " (space-time) and its histogram over the measured window'\n"
     << "set origin 0, 0\nset size 0.56, 0.94\n"
     << "set palette defined (0 '#2c7bb6', 1 '#ffffbf', 2 '#d7191c')\nset format cb '%.2g'\n"
     << "set xlabel 'strain γ̇t'\nset ylabel '" << r.axis << "'\nset cblabel '" << qlabel << "'\nunset key\n"
     << "set autoscale xfix\nset autoscale yfix\nplot " << file << " using 1:2:3 with image\n"
     << "set origin 0.58, 0\nset size 0.42, 0.94\nset autoscale x\nset autoscale y\nunset cblabel\nset key\n";
  // The histogram panel: refit here to draw the curves (the verdict is the same computation).
  std::vector<double> measured;
  for (std::size_t t = 0; t < s.samples(); ++t)
    if (s.measured[t])
      for (int b = 0; b < s.bins; ++b)
        if (std::isfinite(s.values[t * s.bins + b])) measured.push_back(s.values[t * s.bins + b]);
  if (measured.size() < 10) throw InputError("job " + r.job_id + ": too few measured profile values for a histogram");
  PeakOptions po = o.bistability.peaks;
  if (r.verdict.contains("inefficiency")) po.inefficiency = r.verdict["inefficiency"].get<double>();
  const PeakAnalysis a = analyse_peaks(measured, po);
  const Histogram h = make_histogram(measured, 0);
  double global = NAN;
  if (r.verdict.contains("global")) global = r.verdict["global"]["mean"].get<double>();
  std::ostringstream t;
  t << (r.verdict.value("bands_formed", false) ? "bands formed" : "no bands") << " (dashed: global value)";
  plot_histogram_panel(f, "histogram", h, a, qlabel, t.str(), {global});
  sc << "unset multiplot\n";
  f.render();
}

}  // namespace

void make_plot(campaign::Store& store, const PlotOptions& o) {
  if (o.figure == "mu_I") figure_constitutive(store, o, true);
  else if (o.figure == "phi_I") figure_constitutive(store, o, false);
  else if (o.figure == "mu_J") figure_constitutive(store, o, true, RateNumber::J);
  else if (o.figure == "phi_J") figure_constitutive(store, o, false, RateNumber::J);
  else if (o.figure == "fixed_rate") figure_fixed_rate(store, o);
  else if (o.figure == "flow_curves") figure_flow_curves(store, o);
  else if (o.figure == "histograms") figure_histograms(store, o);
  else if (o.figure == "timeseries") figure_timeseries(store, o);
  else if (o.figure == "spacetime") figure_spacetime(store, o);
  else {
    std::string list;
    for (const std::string& n : plot_figures()) list += (list.empty() ? "" : ", ") + n;
    throw InputError("unknown figure '" + o.figure + "'; allowed: " + list);
  }
}

}  // namespace grains::analysis
