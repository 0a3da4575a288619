// Figures of distributions: time series and their histograms with the one- and two-Gaussian fits
// (Fig. 1f: Sigma_xy at fixed volume, bistability; Fig. 1e: the held Sigma_yy of a fixed-stress
// run), and a job's banding profile in space-time (Figs. 2a, 3a).
#include <algorithm>
#include <cmath>
#include <sstream>

#include "analysis/banding.hpp"
#include "analysis/bistability.hpp"
#include "analysis/dataset.hpp"
#include "analysis/plot/figures.hpp"
#include "analysis/plot/gnuplot.hpp"
#include "core/error.hpp"

namespace grains::analysis::figures {

namespace {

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
  constexpr std::size_t kMostPoints = 16;  // four columns of four panels, or 8 colours x 2 dash patterns
  if (results.size() > kMostPoints)
    throw InputError("figure " + o.figure + ": " + std::to_string(results.size()) +
                     " state points are too many for one figure (at most " + std::to_string(kMostPoints) +
                     "); choose with --phi, --shear-rate, "
                     "--state-point or --campaign");
  std::sort(results.begin(), results.end(), [](const BistabilityResult& a, const BistabilityResult& b) {
    return a.point.set_shear_rate != b.point.set_shear_rate ? a.point.set_shear_rate < b.point.set_shear_rate
                                                            : a.point.set_phi < b.point.set_phi;
  });
  return results;
}

// with_protocol = false leaves out a fixed-volume point's protocol name (the figure's panels share it).
std::string point_label(const StatePoint& p, bool with_protocol = true) {
  std::ostringstream t;
  std::string protocol = p.protocol;
  std::replace(protocol.begin(), protocol.end(), '_', ' ');
  if (p.protocol == "fixed_normal_stress")  // its phi is only where it started
    t << "fixed Σ_{yy} = " << p.set_sigma_yy << ", γ̇_d = " << p.set_shear_rate;
  else if (p.protocol == "fixed_shear_stress")
    t << "fixed Σ_{xy} = " << p.set_sigma_xy << ", φ = " << p.set_phi;
  else
    t << (with_protocol ? protocol + " " : std::string()) << "φ = " << p.set_phi << ", γ̇_d = " << p.set_shear_rate;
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

}  // namespace

void timeseries(campaign::Store& store, const PlotOptions& o) {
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
    // Eight colours, then dashed: no two series look alike.
    plot << (k ? ", " : "") << file << " using 1:2 with lines lw 1.5 dt " << 1 + k / 8 << " lc rgb '" << distinct(k) << "' title '"
         << point_label(r.point)
         << " (" << r.fit.peaks.size() << (r.fit.peaks.size() == 1 ? " peak" : " peaks") << ", "
         << realisations_note({r.point}) << ")'";
  }
  s << plot.str() << "\n";
  f.render();
}

void histograms(campaign::Store& store, const PlotOptions& o) {
  const std::vector<BistabilityResult> results = chosen_results(store, o);
  Figure f(o);
  const int cols = results.size() <= 1 ? 1 : results.size() <= 4 ? 2 : results.size() <= 12 ? 3 : 4;
  const int rows = static_cast<int>((results.size() + cols - 1) / cols);
  f.script() << "set multiplot layout " << rows << "," << cols << " title 'P("
             << quantity_label(o.bistability.quantity) << ") with one- and two-Gaussian fits (dotted: stationary values)'\nset key top right font ',9'\n"
             << "set format y ''\n";
  for (std::size_t k = 0; k < results.size(); ++k) {
    const BistabilityResult& r = results[k];
    std::ostringstream t;
    // Four columns leave no room for the protocol's name, which the figure's points share.
    t << point_label(r.point, cols < 4) << " (" << realisations_note({r.point}) << "): " << r.fit.peaks.size()
      << (r.fit.peaks.size() == 1 ? " peak" : " peaks");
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

void spacetime(campaign::Store& store, const PlotOptions& o) {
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

}  // namespace grains::analysis::figures
