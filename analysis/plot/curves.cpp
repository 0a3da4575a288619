// Figures of the constitutive curves: mu(I), phi(I) (or J) at fixed Sigma_yy with the slope
// windows, phi along lines of fixed rate, and the fixed-volume flow curves (Fig. 1a-d, g, h).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "analysis/dataset.hpp"
#include "analysis/plot/figures.hpp"
#include "analysis/plot/gnuplot.hpp"
#include "analysis/reconstruction.hpp"
#include "analysis/slopes.hpp"
#include "core/error.hpp"

namespace grains::analysis::figures {

namespace {

std::vector<FixedStressCurve> require_curves(campaign::Store& store, const PlotOptions& o) {
  const std::vector<FixedStressCurve> curves = fixed_stress_curves(load_state_points(store, o.selection));
  if (curves.empty())
    throw InputError("figure " + o.figure + " needs fixed_normal_stress state points; " + store.path() + " has none");
  return curves;
}

// The x range a constitutive figure shows, as log10 (lo, hi): --x-range where given, else the
// data's, widened to whole decades (as gnuplot's autoscale on a log axis with decade tics). Set
// explicitly, so that the window labels below the axis can be placed without overlapping.
std::pair<double, double> log_x_range(const std::vector<FixedStressCurve>& curves, const PlotOptions& o, RateNumber x) {
  double lo = INFINITY, hi = -INFINITY;
  for (const FixedStressCurve& c : curves)
    for (const StatePoint& p : c.points) {
      const double v = rate_of(p, x).mean;
      if (!(v > 0) || !std::isfinite(v)) continue;
      lo = std::min(lo, std::log10(v));
      hi = std::max(hi, std::log10(v));
    }
  if (!std::isfinite(lo)) lo = -4, hi = 0;
  lo = std::floor(lo);
  hi = std::max(std::ceil(hi), lo + 1);
  if (o.x_min > 0) lo = std::log10(o.x_min);
  if (o.x_max > 0) hi = std::log10(o.x_max);
  if (!(hi > lo)) hi = lo + 1;
  return {lo, hi};
}

void set_x_range(Figure& f, const PlotOptions& o, std::pair<double, double> lx) {
  f.script() << "set xrange [" << num(o.x_min > 0 ? o.x_min : std::pow(10.0, lx.first)) << ":"
             << num(o.x_max > 0 ? o.x_max : std::pow(10.0, lx.second)) << "]\n";
}

// Shaded windows: pink dmu/dI|Sigma < 0, green dphi/dI|gdot > 0, with their significance.
//   - A window that holds family-wise (Holm-adjusted p < 0.05 among every interval tested for
//     it) is shaded solid; one with an interval beyond 2 standard errors that does not hold
//     family-wise is shaded lighter. Both are named in a strip below the axis, under a bar that
//     spans the window: "Σyy = ...: k/n sig., Holm p ..." or "...: k/n at 2σ, Holm p ...".
//   - A candidate window with no interval beyond 2σ is a pale dashed outline, unlabelled; a note
//     in the bottom right corner says what the outlines are.
// Labels of windows that overlap go one row down. Returns the rows used (the caller makes room:
// bottom_margin below).
int shade_windows(Figure& f, const SlopeAnalysis& a, std::pair<double, double> lx) {
  int id = 1, label = 1, arrow = 1, rows = 0;
  struct Placed {
    double lo, hi;  // graph x fraction the label (with its bar) covers
    int row;
  };
  std::vector<Placed> placed;
  const auto frac = [&](double v) { return (std::log10(v) - lx.first) / (lx.second - lx.first); };
  bool outline[2] = {false, false};  // pink, green
  for (const Window& w : a.windows) {
    const bool pink = (w.derivative == "dmu_dI" || w.derivative == "dmu_dJ") && w.family == "sigma_yy" && w.sign < 0;
    const bool green = (w.derivative == "dphi_dI" || w.derivative == "dphi_dJ") && w.family == "shear_rate" && w.sign > 0;
    if (!pink && !green) continue;
    const bool significant = w.significant_intervals > 0, holds = significant && w.holm_p < 0.05;
    const char* colour = pink ? "#ffb6c1" : "#98fb98";
    const char* ink = pink ? "#c71585" : "#228b22";
    const std::string fill = holds ? "0.45 noborder" : significant ? "0.25 noborder" : "0.12 border lc rgb '" + std::string(colour) + "' dt 2";
    f.script() << "set object " << id++ << " rect from first " << num(w.x_lo) << ", graph 0 to first " << num(w.x_hi)
               << ", graph 1 behind fc rgb '" << colour << "' fs transparent solid " << fill << "\n";
    if (!significant) {
      outline[pink ? 0 : 1] = true;
      continue;
    }
    std::ostringstream t;
    if (pink) t << sigma_label(w.family_value);
    else t << "γ̇_d = " << std::setprecision(3) << w.family_value;
    t << ": " << w.significant_intervals << "/" << w.intervals << (holds ? " sig." : " at 2σ") << ", Holm p "
      << (w.holm_p < 1e-4 ? "< 0.0001"
                          : (std::ostringstream() << std::setprecision(w.holm_p >= 0.045 && w.holm_p < 0.055 ? 3 : 2) << w.holm_p).str());
    const std::string text = t.str();
    // The part of the window in view (a zoomed figure may cut it, or leave it out).
    const double a_lo = std::max(0.0, frac(w.x_lo)), a_hi = std::min(1.0, frac(w.x_hi));
    if (!(a_hi > a_lo)) continue;
    // About 0.0075 of the graph's width per character of the 9-point font (UTF-8 counted as
    // bytes errs on the wide side), and the bar's own extent.
    // A label is centred under its bar but kept inside the graph's width where it fits.
    const double half = 0.5 * 0.0075 * static_cast<double>(text.size());
    const double centre = half < 0.5 ? std::clamp(0.5 * (a_lo + a_hi), half, 1 - half) : 0.5;
    const double lo = std::min(a_lo, centre - half) - 0.01, hi = std::max(a_hi, centre + half) + 0.01;
    int row = 0;
    while (std::any_of(placed.begin(), placed.end(), [&](const Placed& p) { return p.row == row && p.lo < hi && lo < p.hi; }))
      ++row;
    placed.push_back({lo, hi, row});
    rows = std::max(rows, row + 1);
    // Rows sit below the tic labels, in character units from the axis (the margin is set to fit).
    f.script() << "set arrow " << arrow++ << " from graph " << num(a_lo) << ", graph 0 to graph " << num(a_hi)
               << ", graph 0 nohead front lw 5 lc rgb '" << ink << "'\n";
    f.script() << "set label " << label++ << " '" << text << "' at graph " << num(centre) << ", graph 0 center offset 0, "
               << num(-2.3 - 1.2 * row) << " font ',9' tc rgb '" << ink << "'\n";
  }
  if (outline[0] || outline[1])
    f.script() << "set label " << label++ << " 'pale dashed boxes: candidate windows, no interval beyond 2σ (n.s.)' at screen 0.99, "
                  "screen 0.02 right font ',9' tc rgb '#808080'\n";
  return rows;
}

// Room below the axis for the window labels' rows, and the x label under them.
void bottom_margin(Figure& f, const std::string& xlabel, int rows) {
  f.script() << "set bmargin " << num(3.5 + 1.2 * rows) << "\nset xlabel '" << xlabel << "'";
  if (rows > 0) f.script() << " offset 0, " << num(-1.2 * rows);
  f.script() << "\n";
}

}  // namespace

void constitutive(campaign::Store& store, const PlotOptions& o, bool mu, RateNumber x) {
  const std::vector<StatePoint> points = load_state_points(store, o.selection);
  const std::vector<FixedStressCurve> curves = require_curves(store, o);
  if (x == RateNumber::J && rate_number_of(points) != RateNumber::J)
    throw InputError("figure " + o.figure + " needs wet (lubricated) fixed_normal_stress runs, whose summaries give the "
                     "viscous number J; " + store.path() + " has dry ones (figures mu_I, phi_I)");
  const SlopeAnalysis slopes = analyse_slopes(curves, fixed_rate_lines(points), x);
  const std::string X = rate_number_name(x);
  Figure f(o);
  f.script() << "set logscale x\nset format x '10^{%L}'\nset ylabel '" << (mu ? "μ" : "φ")
             << "'\n"
             // mu rises with I (the top left is free); phi falls with I and its curves fill the top
             // right, so its key goes to the bottom left (the windows' labels are below the axis).
             << "set key " << (mu ? "left top" : "left bottom") << " box opaque\n";
  const std::pair<double, double> lx = log_x_range(curves, o, x);
  set_x_range(f, o, lx);
  bottom_margin(f, X, shade_windows(f, slopes, lx));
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
         << ramp(k, curves.size()) << "' title '" << sigma_label(curves[k].sigma_yy) << " (" << realisations_note(curves[k].points)
         << ")'";
  }
  f.script() << "set title '" << (mu ? "μ(" : "φ(") << X << ") at fixed Σ_{yy}; pink: ∂μ/∂" << X
             << "|_{Σyy} < 0, green: ∂φ/∂" << X << "|_{γ̇} > 0'\n"
             << plot.str() << "\n";
  f.render();
}

void fixed_rate(campaign::Store& store, const PlotOptions& o) {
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
  f.script() << "set logscale x\nset format x '10^{%L}'\nset ylabel 'φ'\n"
             // phi falls with the rate number: the bottom left is free (columns as long as the
             // list of curves; the windows' labels are below the axis).
             << "set key left bottom maxrows " << std::max<std::size_t>(curves.size(), 1) << " box opaque\n"
             << "set title 'φ(" << X << ") at fixed γ̇_d across Σ_{yy} (purple) over the fixed-Σ_{yy} curves (faded)'\n";
  const std::pair<double, double> lx = log_x_range(curves, o, x);
  set_x_range(f, o, lx);
  bottom_margin(f, X, shade_windows(f, slopes, lx));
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
    t << "γ̇_d = " << std::setprecision(3) << lines[k].shear_rate << " (" << realisations_note(lines[k].points) << ")";
    plot << ", " << file << " using 1:5:2:6 with xyerrorlines pt 5 lw 3 lc rgb '" << purple(k, lines.size()) << "' title '"
         << t.str() << "'";
  }
  f.script() << plot.str() << "\n";
  f.render();
}

void flow_curves(campaign::Store& store, const PlotOptions& o) {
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

  // The rates shown, with at least a third of a decade free at either end: the direct runs'
  // lowest rate (a scan at one rate) would otherwise sit on the axis.
  double g_lo = INFINITY, g_hi = -INFINITY;
  const auto extend = [&](double g) {
    if (g > 0 && std::isfinite(g)) g_lo = std::min(g_lo, g), g_hi = std::max(g_hi, g);
  };
  for (const FixedStressCurve& c : curves)
    for (const StatePoint& p : c.points) extend(p.shear_rate.mean);
  for (const auto& d : direct)
    for (const StatePoint& p : d.second) extend(p.shear_rate.mean);

  std::ostringstream& s = f.script();
  // Two panels over one shared key (the left panel's entries) in the bottom strip.
  s << "set multiplot title 'Fixed-volume flow curves: faded = fixed Σ_{yy} data, grey to black = reconstructed at fixed φ, "
       "colour = direct fixed-V runs'\n"
    << "set logscale xy\nset format x '10^{%L}'\nset format y '10^{%L}'\nset xlabel 'γ̇_d'\n";
  if (std::isfinite(g_lo))
    s << "set xrange [" << num(std::pow(10.0, std::floor(std::log10(g_lo) - 0.3))) << ":"
      << num(std::pow(10.0, std::ceil(std::log10(g_hi) + 0.3))) << "]\n";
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
      t << "φ = " << direct[k].first << " (fixed V, " << realisations_note(direct[k].second) << ")";
      // Eight colours, then the next point type: no two direct curves look alike.
      static constexpr int kPointTypes[] = {9, 5, 7, 11, 13};
      s << ", " << direct_files[k] << " using 7:" << (xy ? "9:8:10" : "11:8:12") << " with xyerrorlines pt "
        << kPointTypes[(k / 8) % 5] << " ps 1.6 lw 2 dt 2 lc rgb '" << distinct(k) << "' title '" << t.str() << "'";
    }
    s << "\n";
  }
  s << "unset multiplot\n";
  f.render();
}

}  // namespace grains::analysis::figures
