#include "run/runner.hpp"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "core/duration_text.hpp"
#include "core/error.hpp"
#include "io/checkpoint.hpp"
#include "io/snapshot_writer.hpp"
#include "observables/profiles.hpp"
#include "run/stop_signals.hpp"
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

const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::Running: return "running";
    case Outcome::Completed: return "completed";
    case Outcome::TargetErrorReached: return "target_error_reached";
    case Outcome::MaxStrainReached: return "max_strain_reached";
    case Outcome::Arrested: return "arrested";
  }
  return "?";
}

namespace {

// The quantities the progress line shows: those a target-error stop watches (the scene's, else
// the protocol's, default_target_quantities).
std::vector<std::string> progress_quantities(const Scene& s) {
  return s.run.target_quantities.empty() ? s.protocol.default_target_quantities() : s.run.target_quantities;
}
}  // namespace

Runner::Runner(const Scene& scene, RunOptions options) : scene_(scene), opt_(std::move(options)), sim_(scene) {
  if (opt_.threads > 0) sim_.set_threads(opt_.threads);
  const double ds = scene_.run.sample_every_strain;
  if (const auto& p = scene_.observables.profiles) profiles_ = std::make_unique<ProfileRecorder>(*p, ds, opt_.out_dir);
  if (const auto& sn = scene_.observables.snapshots)
    snapshots_ = std::make_unique<SnapshotWriter>(parse_snapshot_format(sn->format), opt_.out_dir,
                                                  std::lround(sn->every_strain / ds));
}

Runner::~Runner() = default;

double Runner::cpu_now() const { return st_.cpu_used + cpu_seconds() - session_cpu_start_; }
double Runner::wall_now() const { return st_.wall_used + wall_seconds() - session_wall_start_; }

std::string Runner::canonical_scene() const {
  nlohmann::json j = scene_.json;
  j.erase("threads");  // a resource, not physics: a run may resume on another thread count
  return j.dump();
}

void Runner::open_timeseries(bool append) {
  if (profiles_) profiles_->open(append);
  if (snapshots_) snapshots_->open(append);
  if (opt_.out_dir.empty()) return;
  const std::string path = opt_.out_dir + "/timeseries.csv";
  if (append) {
    // Drop rows written after the checkpoint: they will be produced again.
    truncate_for_resume(path, st_.timeseries_bytes);
    timeseries_ = std::make_unique<std::ofstream>(path, std::ios::app);
  } else {
    timeseries_ = std::make_unique<std::ofstream>(path, std::ios::trunc);
    *timeseries_ << "step,time,strain,measured,sigma_xy,sigma_yy,sigma_xx,sigma_zz,sigma_xz,sigma_yz,"
                    "kinetic_sigma_xy,kinetic_sigma_yy,kinetic_sigma_xx,kinetic_sigma_zz,phi,z,"
                    "z_without_rattlers,rattler_fraction,kinetic_energy,rotational_energy,ly,shear_rate,"
                    "cpu_seconds";
    if (sim_.wet()) *timeseries_ << ",lubrication_sigma_xy,lubrication_sigma_yy";
    *timeseries_ << "\n";
  }
  if (!*timeseries_) throw InputError("cannot write " + path);
  *timeseries_ << std::setprecision(10);
}

void Runner::take_sample() {
  Sample s = sim_.sample();
  s.cpu_seconds = cpu_now();
  const bool measured = st_.phase == static_cast<int>(Phase::Measure);
  if (measured) samples_.push_back(s);
  ++st_.total_samples;
  if (profiles_ && profiles_->due(st_.next_sample))
    profiles_->record(sim_.particles(), sim_.box(), sim_.particle_virial(), s.step, s.strain, measured, s.pair().yy(),
                      s.pair().xy());
  if (snapshots_ && snapshots_->due(st_.next_sample))
    snapshots_->write(sim_.particles(), sim_.box(), s.step, s.time, s.strain);
  if (!timeseries_) return;
  std::ostream& o = *timeseries_;
  const StressTensor pair = s.pair();
  o << s.step << ',' << s.time << ',' << s.strain << ',' << (measured ? 1 : 0) << ',' << pair.xy() << ','
    << pair.yy() << ',' << pair.xx() << ',' << pair.zz() << ',' << pair.sigma[2] << ','
    << pair.sigma[5] << ',' << s.kinetic.xy() << ',' << s.kinetic.yy() << ',' << s.kinetic.xx() << ','
    << s.kinetic.zz() << ',' << s.phi << ',' << s.z.z << ',' << s.z.z_without_rattlers << ','
    << s.z.rattler_fraction << ',' << s.energy.translational << ',' << s.energy.rotational << ',' << s.ly << ','
    << s.shear_rate << ',' << s.cpu_seconds;
  if (sim_.wet()) o << ',' << s.lubrication.xy() << ',' << s.lubrication.yy();
  o << '\n';
}

void Runner::update_phase() {
  if (st_.phase == static_cast<int>(Phase::Startup) && !sim_.protocol().in_startup()) {
    st_.phase = static_cast<int>(Phase::Transient);
    st_.measure_start = sim_.protocol().startup_end_strain() + scene_.run.transient_strain;
  }
  const double dstrain = sim_.box().shear_rate * scene_.run.dt;
  if (st_.phase == static_cast<int>(Phase::Transient) && sim_.strain() >= st_.measure_start - 0.5 * dstrain) {
    st_.phase = static_cast<int>(Phase::Measure);
    st_.measure_start = sim_.strain();
    sim_.protocol().begin_measurement();
    sim_.begin_energy_audit();
  }
}

bool Runner::finished() {
  if (sim_.protocol().arrested()) {
    outcome_ = Outcome::Arrested;
    return true;
  }
  if (st_.phase != static_cast<int>(Phase::Measure) || samples_.empty()) return false;
  const double ds = scene_.run.sample_every_strain;
  const double measured = samples_.back().strain - st_.measure_start;
  if (measured < scene_.run.measure_strain - 0.5 * ds) return false;
  if (scene_.run.target_relative_error <= 0) {
    outcome_ = Outcome::Completed;
    return true;
  }
  // Target error: every target quantity below it (checked every 10 samples: O(n) each).
  if (samples_.size() % 10 == 0) {
    const SeriesSet s = measured_series(samples_);
    bool all = true;
    for (const std::string& q : scene_.run.target_quantities) {
      const BlockEstimate e = estimate(s, q);
      if (!e.converged || e.mean == 0 || std::fabs(e.stderr_ / e.mean) > scene_.run.target_relative_error) all = false;
    }
    if (all) {
      outcome_ = Outcome::TargetErrorReached;
      return true;
    }
  }
  if (sim_.strain() >= scene_.run.max_strain - 0.5 * ds) {
    outcome_ = Outcome::MaxStrainReached;
    return true;
  }
  return false;
}

void Runner::progress(bool final) {
  const double now = wall_seconds();
  if (!final && now - last_progress_ < scene_.run.progress_every_seconds) return;
  last_progress_ = now;
  if (timeseries_) timeseries_->flush();
  const double strain = sim_.strain();
  const double end = st_.phase == static_cast<int>(Phase::Startup)
                         ? scene_.run.transient_strain + scene_.run.measure_strain + strain
                         : st_.measure_start + scene_.run.measure_strain;
  const double elapsed = now - session_wall_start_ - (st_.resumes == 0 ? st_.prepare_wall : 0.0);
  const double rate = (sim_.step_count() - st_.steps_at_session_start) / std::max(1e-9, elapsed);
  const double dstrain = sim_.box().shear_rate * scene_.run.dt;
  const double eta = dstrain > 0 ? (end - strain) / dstrain / std::max(rate, 1e-9) : NAN;
  static const char* names[] = {"start-up", "transient", "measure"};
  const char* phase = final ? outcome_name(outcome_) : names[st_.phase];
  if (opt_.progress_file.empty() && !opt_.progress) return;
  // The running estimates of the measured window (once it has a few samples).
  std::vector<std::pair<std::string, BlockEstimate>> running;
  if (samples_.size() >= 8) {
    const SeriesSet s = measured_series(samples_);
    for (const std::string& q : progress_quantities(scene_)) running.emplace_back(q, estimate(s, q));
  }
  if (!opt_.progress_file.empty()) {
    nlohmann::json p = {{"phase", phase}, {"strain", strain}, {"target_strain", end},
                        {"steps", sim_.step_count()}, {"steps_per_second", rate},
                        {"eta_seconds", final ? 0.0 : (std::isfinite(eta) ? eta : -1.0)}};
    for (const auto& [q, e] : running) p["estimates"][q] = {{"mean", e.mean}, {"stderr", e.stderr_}};
    write_file_atomically(opt_.progress_file, p.dump() + "\n");
  }
  if (!opt_.progress) return;
  std::ostringstream o;
  o << "[grains] " << std::left << std::setw(9) << phase << std::right << " strain " << std::fixed
    << std::setprecision(3) << strain << "/" << end << std::defaultfloat << std::setprecision(3) << "  " << rate
    << " steps/s  ETA " << (final ? "0s" : duration_text(eta));
  for (const auto& [q, e] : running) o << "  " << q << " " << e.mean << " +- " << e.stderr_;
  std::cerr << o.str() << std::endl;
}

void Runner::write_checkpoint() {
  if (opt_.out_dir.empty()) return;
  if (timeseries_) timeseries_->flush();
  State st = st_;
  st.cpu_used = cpu_now();
  st.wall_used = wall_now();
  st.timeseries_bytes = timeseries_ ? static_cast<std::uint64_t>(timeseries_->tellp()) : 0;
  BinaryWriter w;
  w.put(st);
  w.put_vector(samples_);
  sim_.save_state(w);
  if (profiles_) profiles_->save(w);
  if (snapshots_) snapshots_->save(w);
  grains::write_checkpoint(checkpoint_path(opt_.out_dir), {kGitVersion, canonical_scene()}, w.bytes());
  last_checkpoint_ = wall_seconds();
}

nlohmann::json Runner::summary() const {
  const double viscosity = scene_.lubrication ? scene_.lubrication->viscosity : 0.0;
  nlohmann::json out = steady_state_json(samples_, scene_.run.sample_every_strain, viscosity);
  if (sim_.wet()) {
    out["lubrication"] = {{"scheme", scene_.lubrication->scheme},
                          {"log_terms", scene_.lubrication->log_terms},
                          {"pairs_last_step", sim_.last_lubrication_stats().pairs},
                          {"solver_iterations_last_step", sim_.last_lubrication_stats().iterations},
                          {"solver_iterations_mean", sim_.mean_lubrication_iterations()}};
    if (scene_.lubrication->log_terms && scene_.lubrication->scheme == "implicit")
      out["lubrication"]["tangential_solver_iterations_mean"] = sim_.mean_tangential_lubrication_iterations();
  }
  out["outcome"] = outcome_name(outcome_);
  {
    const TimeStepLimits lim = contact_time_step_limits(scene_);
    out["time_step"] = {{"dt", scene_.run.dt},
                        {"source", scene_.run.dt_chosen ? "chosen" : "given"},
                        {"contact_time", lim.contact_time},
                        {"contact_time_over_dt", lim.contact_time / scene_.run.dt},
                        {"accurate_up_to", lim.recommended}};
    if (scene_.run.dt_chosen && scene_.json["run"].contains("dt_rule")) out["time_step"]["rule"] = scene_.json["run"]["dt_rule"];
  }
  out["warnings"] = scene_warnings(scene_);
  double max_overlap = 0;
  for (const Sample& x : samples_) max_overlap = std::max(max_overlap, x.max_overlap_ratio);
  out["max_overlap_ratio"] = max_overlap;
  out["protocol"] = scene_.protocol.name();
  if (nlohmann::json r = sim_.protocol().report(); !r.is_null()) out["set_point"] = r;
  if (sim_.audited()) out["energy_balance"] = sim_.energy_audit_report();
  if (profiles_) out["banding"] = profiles_->banding_summary();
  if (snapshots_)
    out["snapshots"] = {{"format", scene_.observables.snapshots->format}, {"frames", snapshots_->frames()},
                        {"file", std::filesystem::path(snapshots_->path()).filename().string()}};
  out["measure_start_strain"] = st_.measure_start;
  out["measured_strain"] = samples_.empty() ? 0.0 : samples_.back().strain - st_.measure_start;
  out["n_particles"] = scene_.particles.count;
  out["steps"] = sim_.step_count();
  out["samples"] = samples_.size();
  out["strain"] = sim_.strain();
  const double wall = wall_now(), cpu = cpu_now();
  out["wall_seconds"] = wall;
  out["cpu_seconds"] = cpu;
  out["prepare_wall_seconds"] = st_.prepare_wall;
  out["steps_per_second"] = sim_.step_count() / std::max(1e-9, wall - st_.prepare_wall);
  out["neighbor_builds"] = sim_.neighbors().builds();
  out["threads"] = sim_.threads();
  out["resumes"] = st_.resumes;
  out["box"] = {sim_.box().lx, sim_.box().ly, sim_.box().lz};
  out["code_version"] = std::string(kGitVersion);
  out["scene"] = scene_.json;
  return out;
}

nlohmann::json Runner::run() {
  session_wall_start_ = wall_seconds();
  session_cpu_start_ = cpu_seconds();
  if (opt_.progress)
    for (const std::string& w : scene_warnings(scene_)) std::cerr << "[grains] warning: " << w << "\n";
  if (!opt_.out_dir.empty()) {
    std::filesystem::create_directories(opt_.out_dir);
    write_file_atomically(opt_.out_dir + "/scene.json", scene_.json.dump(2) + "\n");
    std::filesystem::remove(opt_.out_dir + "/summary.json");
    std::filesystem::remove(checkpoint_path(opt_.out_dir));
  }
  if (opt_.progress)
    std::cerr << "[grains] preparing " << scene_.particles.count << " particles at phi " << scene_.protocol.packing_phi() << "\n";
  sim_.prepare();
  st_ = State{};
  st_.phase = sim_.protocol().in_startup() ? static_cast<int>(Phase::Startup) : static_cast<int>(Phase::Transient);
  st_.measure_start = scene_.run.transient_strain;
  st_.prepare_wall = wall_seconds() - session_wall_start_;
  open_timeseries(false);
  return loop();
}

nlohmann::json Runner::resume() {
  session_wall_start_ = wall_seconds();
  session_cpu_start_ = cpu_seconds();
  const std::string payload = read_checkpoint(checkpoint_path(opt_.out_dir), {kGitVersion, canonical_scene()});
  BinaryReader r(payload.data(), payload.size());
  st_ = r.get<State>();
  r.get_vector(samples_);
  sim_.load_state(r);
  if (profiles_) profiles_->load(r);
  if (snapshots_) snapshots_->load(r);
  if (!r.at_end()) throw CheckpointError("trailing data in " + checkpoint_path(opt_.out_dir));
  ++st_.resumes;
  st_.steps_at_session_start = sim_.step_count();
  open_timeseries(true);
  if (opt_.progress)
    std::cerr << "[grains] resumed at step " << sim_.step_count() << ", strain " << sim_.strain() << "\n";
  return loop();
}

nlohmann::json Runner::loop() {
  st_.steps_at_session_start = sim_.step_count();
  last_progress_ = last_checkpoint_ = wall_seconds();
  const double ds = scene_.run.sample_every_strain;
  long steps_this_session = 0;
  try {
    while (true) {
      if (const int sig = stop_signal(); sig != 0 || steps_this_session == stop_after_steps_) {
        write_checkpoint();
        throw Interrupted(sig, "stopped at step " + std::to_string(sim_.step_count()) + " (strain " +
                                   std::to_string(sim_.strain()) + "), checkpoint written");
      }
      // Sample at the step nearest to strain k * ds; only that step accumulates the stress.
      const double dstrain = sim_.box().shear_rate * scene_.run.dt;
      const bool sample_now = dstrain > 0 && sim_.strain() + 1.5 * dstrain >= st_.next_sample * ds;
      if (sample_now && profiles_ && profiles_->due(st_.next_sample)) sim_.request_particle_stress();
      sim_.step(sample_now, sample_now);
      ++steps_this_session;
      if (sample_now) {
        take_sample();
        ++st_.next_sample;
      }
      update_phase();
      if ((sample_now || sim_.protocol().arrested()) && finished()) break;
      if ((steps_this_session & 255) == 0) {
        progress(false);
        if (opt_.checkpoint_minutes > 0 && wall_seconds() - last_checkpoint_ >= 60 * opt_.checkpoint_minutes)
          write_checkpoint();
      }
    }
  } catch (const InstabilityError& e) {
    // Keep what was recorded: the time series so far and the last checkpoint stay on disk.
    if (timeseries_) timeseries_->flush();
    if (profiles_) profiles_->flush();
    if (snapshots_) snapshots_->flush();
    if (!opt_.out_dir.empty()) write_file_atomically(opt_.out_dir + "/failure.txt", std::string(e.what()) + "\n");
    throw;
  }
  progress(true);
  nlohmann::json s = summary();
  if (timeseries_) timeseries_->flush();
  if (profiles_) profiles_->flush();
  if (snapshots_) snapshots_->flush();
  if (!opt_.out_dir.empty()) {
    write_file_atomically(opt_.out_dir + "/summary.json", s.dump(2) + "\n");
    std::filesystem::remove(checkpoint_path(opt_.out_dir));
  }
  return s;
}

}  // namespace grains
