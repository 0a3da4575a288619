#include "analysis/plot/gnuplot.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>

#include "core/error.hpp"

namespace grains::analysis::figures {

namespace fs = std::filesystem;

std::string num(double v) {
  if (!std::isfinite(v)) return "NaN";
  std::ostringstream o;
  o << std::setprecision(10) << v;
  return o.str();
}
double e0(double e) { return std::isfinite(e) ? e : 0.0; }

std::string ramp(std::size_t k, std::size_t n, double fade) {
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
std::string sigma_label(double s) {
  std::ostringstream o;
  o << "Σ_{yy} = " << std::setprecision(3) << s;
  return o.str();
}

std::string realisations_note(const std::vector<StatePoint>& pts) {
  if (pts.empty()) return "";
  int lo = pts.front().realisations, hi = lo;
  for (const StatePoint& p : pts) {
    lo = std::min(lo, p.realisations);
    hi = std::max(hi, p.realisations);
  }
  return "n = " + std::to_string(lo) + (hi > lo ? "–" + std::to_string(hi) : std::string());
}

std::string curve_table(const std::vector<StatePoint>& pts, RateNumber x) {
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

Figure::Figure(const PlotOptions& o) : opt_(o) {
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

Figure::~Figure() {
  if (scratch_ && !keep_) {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
}

std::string Figure::data(const std::string& name, const std::string& content) {
  const std::string path = (fs::path(dir_) / name).string();
  std::ofstream f(path);
  f << content;
  if (!f) throw InputError("cannot write " + path);
  return quote(fs::absolute(path).string());
}

void Figure::render() {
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

}  // namespace grains::analysis::figures
