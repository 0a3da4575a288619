#include "run/runner.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "core/error.hpp"
#include "run/summary.hpp"
#include "version.hpp"

namespace grains {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double wall_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

namespace {
std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  std::ostringstream o;
  const long t = static_cast<long>(s + 0.5);
  if (t >= 3600) o << t / 3600 << "h" << std::setw(2) << std::setfill('0') << (t % 3600) / 60 << "m";
  else if (t >= 60) o << t / 60 << "m" << std::setw(2) << std::setfill('0') << t % 60 << "s";
  else o << t << "s";
  return o.str();
}
}  // namespace

Runner::Runner(const Scene& scene, RunOptions options) : scene_(scene), opt_(std::move(options)), sim_(scene) {
  if (opt_.threads > 0) sim_.set_threads(opt_.threads);
}

void Runner::open_timeseries() {
  if (opt_.out_dir.empty()) return;
  std::filesystem::create_directories(opt_.out_dir);
  timeseries_ = std::make_unique<std::ofstream>(opt_.out_dir + "/timeseries.csv");
  if (!*timeseries_) throw InputError("cannot write " + opt_.out_dir + "/timeseries.csv");
  *timeseries_ << "step,time,strain,measured,sigma_xy,sigma_yy,sigma_xx,sigma_zz,sigma_xz,sigma_yz,"
                  "kinetic_sigma_xy,kinetic_sigma_yy,kinetic_sigma_xx,kinetic_sigma_zz,phi,z,"
                  "z_without_rattlers,rattler_fraction,kinetic_energy,rotational_energy,ly,shear_rate\n";
  *timeseries_ << std::setprecision(10);
}

void Runner::write_row(const Sample& s, bool measured) {
  if (!timeseries_) return;
  std::ostream& o = *timeseries_;
  o << s.step << ',' << s.time << ',' << s.strain << ',' << (measured ? 1 : 0) << ',' << s.contact.xy() << ','
    << s.contact.yy() << ',' << s.contact.xx() << ',' << s.contact.zz() << ',' << s.contact.sigma[2] << ','
    << s.contact.sigma[5] << ',' << s.kinetic.xy() << ',' << s.kinetic.yy() << ',' << s.kinetic.xx() << ','
    << s.kinetic.zz() << ',' << s.phi << ',' << s.z.z << ',' << s.z.z_without_rattlers << ','
    << s.z.rattler_fraction << ',' << s.energy.translational << ',' << s.energy.rotational << ',' << s.ly << ','
    << s.shear_rate << '\n';
}

void Runner::take_sample() {
  const Sample s = sim_.sample();
  const bool measured = s.strain > scene_.run.transient_strain * (1 + 1e-12) + 1e-12;
  if (measured) samples_.push_back(s);
  ++total_samples_;
  write_row(s, measured);
}

void Runner::progress(bool final) {
  if (!opt_.progress) return;
  const double now = wall_seconds();
  if (!final && now - last_progress_ < scene_.run.progress_every_seconds) return;
  last_progress_ = now;
  const double end = scene_.run.transient_strain + scene_.run.measure_strain;
  const double strain = sim_.strain();
  const double elapsed = now - wall_start_ - wall_prepare_;
  const double rate = (sim_.step_count() - steps_at_start_) / std::max(1e-9, elapsed);
  const double eta = sim_.box().shear_rate > 0
                         ? (end - strain) / (sim_.box().shear_rate * scene_.run.dt) / std::max(rate, 1e-9)
                         : NAN;
  std::ostringstream o;
  o << "[grains] " << (strain <= scene_.run.transient_strain ? "transient" : "measure  ") << " strain "
    << std::fixed << std::setprecision(3) << strain << "/" << end << std::defaultfloat << std::setprecision(3)
    << "  " << rate << " steps/s  ETA " << (final ? "done" : duration_text(eta));
  if (samples_.size() >= 8) {
    const SeriesSet s = measured_series(samples_);
    const BlockEstimate xy = block_average(s.get("sigma_xy"));
    const BlockEstimate mu = ratio_block_average(s.get("sigma_xy"), s.get("sigma_yy"));
    o << "  Sxy " << xy.mean << " +- " << xy.stderr_ << "  mu " << mu.mean << " +- " << mu.stderr_;
  }
  std::cerr << o.str() << std::endl;
}

nlohmann::json Runner::summary() const {
  nlohmann::json out = steady_state_json(samples_, scene_.run.sample_every_strain);
  const double wall = wall_seconds() - wall_start_;
  const double cpu = cpu_seconds() - cpu_start_;
  out["n_particles"] = scene_.particles.count;
  out["steps"] = sim_.step_count();
  out["samples"] = samples_.size();
  out["strain"] = sim_.strain();
  out["wall_seconds"] = wall;
  out["cpu_seconds"] = cpu;
  out["prepare_wall_seconds"] = wall_prepare_;
  const double run_wall = wall - wall_prepare_;
  out["steps_per_second"] = sim_.step_count() / std::max(1e-9, run_wall);
  out["neighbor_builds"] = sim_.neighbors().builds();
  out["threads"] = sim_.threads();
  out["box"] = {sim_.box().lx, sim_.box().ly, sim_.box().lz};
  out["code_version"] = std::string(kGitVersion);
  out["scene"] = scene_.json;
  return out;
}

nlohmann::json Runner::run() {
  wall_start_ = wall_seconds();
  cpu_start_ = cpu_seconds();
  last_progress_ = wall_start_;
  const TimeStepLimits lim = contact_time_step_limits(scene_);
  if (scene_.run.dt > lim.recommended && opt_.progress)
    std::cerr << "[grains] warning: dt = " << scene_.run.dt << " is above the recommended " << lim.recommended
              << " (contact time / 50) for the stiffest contact; results may depend on dt\n";
  if (opt_.progress) std::cerr << "[grains] preparing " << scene_.particles.count << " particles at phi "
                               << scene_.protocol.phi << "\n";
  sim_.prepare();
  wall_prepare_ = wall_seconds() - wall_start_;
  steps_at_start_ = sim_.step_count();
  last_progress_ = wall_seconds();
  open_timeseries();

  const double end = scene_.run.transient_strain + scene_.run.measure_strain;
  const double ds = scene_.run.sample_every_strain;
  const long last_sample = static_cast<long>(std::llround(end / ds));
  while (next_sample_ <= last_sample) {
    // Sample when the strain reaches k * ds; the stress is accumulated in that step only.
    const double target = next_sample_ * ds;
    const double dstrain = sim_.box().shear_rate * scene_.run.dt;
    const bool sample_now = sim_.strain() + 1.5 * dstrain >= target;  // the step nearest to target
    sim_.step(sample_now);
    if (sample_now) {
      take_sample();
      ++next_sample_;
    }
    progress(false);
  }
  progress(true);
  nlohmann::json s = summary();
  if (timeseries_) timeseries_->flush();
  if (!opt_.out_dir.empty()) {
    const std::string tmp = opt_.out_dir + "/summary.json.tmp";
    {
      std::ofstream o(tmp);
      o << s.dump(2) << "\n";
    }
    std::filesystem::rename(tmp, opt_.out_dir + "/summary.json");
  }
  return s;
}

}  // namespace grains
