#include "campaign/scheduler.hpp"

#include "campaign/cost_model.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "campaign/job_directory.hpp"
#include "campaign/job_identity.hpp"
#include "campaign/slurm.hpp"
#include "core/duration_text.hpp"
#include "core/error.hpp"
#include "io/checkpoint.hpp"

namespace grains::campaign {

namespace fs = std::filesystem;

namespace {

double monotonic_seconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}


std::string short_id(const std::string& id) { return id.substr(0, 12); }


// The signals the scheduler waits for synchronously (sigtimedwait), blocked while it runs.
sigset_t scheduler_signals() {
  sigset_t s;
  sigemptyset(&s);
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGCHLD}) sigaddset(&s, sig);
  return s;
}

class BlockedSignals {
 public:
  BlockedSignals() {
    const sigset_t s = scheduler_signals();
    sigprocmask(SIG_BLOCK, &s, &old_);
  }
  ~BlockedSignals() { sigprocmask(SIG_SETMASK, &old_, nullptr); }

 private:
  sigset_t old_;
};

}  // namespace

EngineFeatures probe_engine(const std::string& executable) {
  const std::string help = capture_output(executable, {"run", "--help"});
  EngineFeatures f;
  f.resume = help.find("--resume") != std::string::npos;
  f.progress_file = help.find("--progress-file") != std::string::npos;
  f.checkpoint_minutes = help.find("--checkpoint-minutes") != std::string::npos;
  return f;
}

SchedulerOptions scheduler_options(const CampaignSpec& spec, const ResourceOverrides& ov, int cores) {
  SchedulerOptions o;
  o.threads_per_job = ov.threads_per_job.value_or(spec.resources.threads_per_job);
  const int requested = ov.concurrent_jobs.value_or(spec.resources.concurrent_jobs);
  o.concurrent_jobs = requested > 0 ? requested : std::max(1, cores / o.threads_per_job);
  if (static_cast<long>(o.concurrent_jobs) * o.threads_per_job > cores) {
    const std::string field = ov.concurrent_jobs                 ? "--jobs"
                              : spec.resources.concurrent_jobs > 0 ? "campaign.resources.concurrent_jobs"
                              : ov.threads_per_job                 ? "--threads"
                                                                   : "campaign.resources.threads_per_job";
    throw InputError("invalid resources:\n  " + field + ": " + std::to_string(o.concurrent_jobs) + " jobs x " +
                     std::to_string(o.threads_per_job) + " threads = " +
                     std::to_string(o.concurrent_jobs * o.threads_per_job) + " exceeds the " + std::to_string(cores) +
                     " cores available; allowed: concurrent jobs x threads per job <= " + std::to_string(cores));
  }
  o.max_attempts = ov.max_attempts.value_or(spec.resources.max_attempts);
  o.checkpoint_minutes = spec.resources.checkpoint_minutes;
  o.timeseries_mode = spec.timeseries;
  o.executable = current_executable();
  return o;
}

int RunReport::exit_code() const {
  if (stop_signal) return grains::exit_code::stopped_by(stop_signal);
  return counts.get(job_state::failed) > 0 ? grains::exit_code::internal_error : grains::exit_code::done;
}

Scheduler::Scheduler(Store& store, const CampaignSpec& spec, SchedulerOptions options)
    : store_(store), spec_(spec), opt_(std::move(options)), owner_(this_process()) {}

Scheduler::~Scheduler() {
  if (running_.empty()) return;
  for (auto& [pid, r] : running_) ::kill(-pid, SIGTERM);
  for (auto& [pid, r] : running_) {
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    try {
      store_.finish_interrupted(r.job, owner_, decode_wait_status(status).as_int());
    } catch (...) {
      // Left as running: the next campaign process recovers it (this one will be gone).
    }
  }
}

std::ostream& Scheduler::log() const { return opt_.log ? *opt_.log : std::cerr; }

bool Scheduler::ingest_if_complete(const ClaimedJob& job, std::string& why_not) {
  if (!ingest_job_directory(store_, job, owner_, opt_.timeseries_mode, why_not)) return false;
  unfinished_.erase(job.id);
  return true;
}

Scheduler::Start Scheduler::start_job(const JobRow& row) {
  const std::string dir = store_.job_dir(row.id);
  fs::create_directories(dir);
  std::optional<DirectoryLock> lock = DirectoryLock::try_acquire(dir + "/" + job_files::lock);
  if (!lock) return Start::Busy;  // a run of it is still exiting (or someone else's is running)
  const bool resume = features_.resume && can_resume(dir);
  const std::optional<ClaimedJob> claimed = store_.claim(row.id, owner_, opt_.max_attempts, resume);
  if (!claimed) return Start::Skipped;

  // "done" is a postcondition: a run that completed while no campaign process watched it counts.
  std::string why;
  if (ingest_if_complete(*claimed, why)) {
    ++report_.recovered;
    return Start::Ingested;
  }
  prepare_job_directory(store_, row.id, opt_.threads_per_job, resume);

  ChildSpec child;
  child.executable = opt_.executable;
  child.args = {"run"};
  if (resume) child.args.insert(child.args.end(), {"--resume", dir});  // the scene comes from DIR/scene.json
  else child.args.insert(child.args.end(), {dir + "/" + job_files::scene, "--out", dir});
  child.args.insert(child.args.end(), {"--threads", std::to_string(opt_.threads_per_job), "--quiet"});
  if (features_.progress_file) child.args.insert(child.args.end(), {"--progress-file", dir + "/" + job_files::progress});
  if (features_.checkpoint_minutes) {
    std::ostringstream m;
    m << opt_.checkpoint_minutes;
    child.args.insert(child.args.end(), {"--checkpoint-minutes", m.str()});
  }
  child.stdout_path = dir + "/" + job_files::stdout_log;
  child.stderr_path = dir + "/" + job_files::stderr_log;
  child.inherit_fd = lock->fd();
  pid_t pid = 0;
  try {
    pid = start_child(child);
  } catch (...) {
    store_.release(*claimed, owner_, "abandoned");
    throw;
  }
  store_.set_child(*claimed, pid);
  Running r{*claimed, std::move(*lock), pid, resume, monotonic_seconds()};
  running_.emplace(pid, std::move(r));
  ++report_.started;
  return Start::Started;
}

void Scheduler::handle_exit(Running& r, const ExitStatus& status) {
  const std::string& id = r.job.id;
  const std::string dir = store_.job_dir(id);
  const double seconds = monotonic_seconds() - r.started;
  const bool interrupted = status.exited() ? grains::exit_code::is_interrupted(status.code)
                                           : (status.signal == SIGINT || status.signal == SIGTERM);
  std::string why;
  if ((status.exited() && status.code == 0) || interrupted) {
    if (ingest_if_complete(r.job, why)) {  // interrupted: it may have finished just before the signal
      ++report_.finished;
      const auto w = work_.find(id);
      if (!r.resumed && w != work_.end() && std::isfinite(w->second)) {
        finished_work_ += w->second;
        finished_seconds_ += seconds;
      }
      return;
    }
  }
  if (interrupted) {
    store_.finish_interrupted(r.job, owner_, status.as_int());
    if (auto row = store_.job(id)) unfinished_[id] = *row;
    if (!stop_signal_) queue_.push_back(id);  // signalled by someone else: it continues later in this run
    return;
  }
  if (r.resumed && status.exited() && (status.code == 4 || status.code == 2)) {
    // The checkpoint cannot be used (other version, truncated, ...): start again from the scene.
    const std::string reason = release_refused_checkpoint(store_, r.job, owner_, status.as_int());
    if (auto row = store_.job(id)) unfinished_[id] = *row;
    if (!stop_signal_) queue_.push_front(id);
    log() << "[campaign " << spec_.name << "] job " << short_id(id) << ": checkpoint refused (" << status.describe()
          << (reason.empty() ? "" : ": " + reason) << "), starting it again from its scene\n";
    return;
  }
  std::string error = status.describe();
  if (status.exited() && status.code == 0) error += ", but its results cannot be used: " + why;
  const std::string tail = log_tail(dir + "/" + job_files::stderr_log);
  if (!tail.empty()) error += "\n" + tail;
  store_.finish_failed(r.job, owner_, status.as_int(), error);
  ++report_.failed_runs;
  const std::optional<JobRow> row = store_.job(id);
  if (!row) return;
  unfinished_[id] = *row;
  const bool retry = row->attempts < opt_.max_attempts && !stop_signal_;
  if (retry) queue_.push_back(id);
  const std::string first_line = error.substr(0, error.find('\n'));
  log() << "[campaign " << spec_.name << "] job " << short_id(id) << " (" << point_text(*row) << ") failed: " << first_line
        << " (attempt " << row->attempts << " of " << opt_.max_attempts << (retry ? ", will retry)" : ")") << "\n";
}

Scheduler::Recovery Scheduler::recover_stale() {
  Recovery rec;
  for (const HeldJob& h : store_.held_jobs()) {
    if (h.owner.host == owner_.host && h.owner.pid == owner_.pid && h.owner.start == owner_.start) continue;
    const bool host_gone = h.owner.host != owner_.host && !is_slurm_owner(h.owner) &&
                           std::find(opt_.hosts_gone.begin(), opt_.hosts_gone.end(), h.owner.host) != opt_.hosts_gone.end();
    if (!host_gone && liveness(h.owner) != Liveness::Gone) {
      if (unfinished_.count(h.id)) ++rec.elsewhere;
      continue;
    }
    const std::string dir = store_.job_dir(h.id);
    std::optional<DirectoryLock> lock;
    if (fs::exists(dir)) {
      lock = DirectoryLock::try_acquire(dir + "/" + job_files::lock);
      if (!lock) {  // its run is still writing its checkpoint and exiting
        if (unfinished_.count(h.id)) ++rec.busy;
        continue;
      }
    }
    const std::optional<ClaimedJob> job = store_.take_over(h, owner_);
    if (!job) continue;
    ++report_.recovered;
    std::string why;
    if (lock && ingest_if_complete(*job, why)) continue;
    store_.release(*job, owner_, "abandoned");
    const auto it = unfinished_.find(h.id);
    if (it != unfinished_.end()) {
      it->second.state = job_state::pending;
      rec.requeue.push_back(h.id);
    }
  }
  return rec;
}

void Scheduler::stop_children(int signal) {
  for (auto& [pid, r] : running_)
    if (::kill(-pid, signal) != 0) ::kill(pid, signal);
}

void Scheduler::reap() {
  while (true) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid <= 0) break;
    const auto it = running_.find(pid);
    if (it == running_.end()) continue;
    Running r = std::move(it->second);
    running_.erase(it);
    handle_exit(r, decode_wait_status(status));
  }
}

std::string Scheduler::eta_text() const {
  // How much faster this machine runs than the cost model predicts: from the fresh runs that
  // finished here, else from the running jobs' progress files, else the model as it is.
  const double now = monotonic_seconds();
  double speed = finished_seconds_ > 0 ? finished_work_ / finished_seconds_ : NAN;
  double remaining = 0;
  bool known = true;
  std::vector<std::pair<double, const Running*>> pending_estimate;
  double progress_speed = 0;
  int progress_jobs = 0;
  for (const auto& [pid, r] : running_) {
    const auto progress = read_progress(store_.job_dir(r.job.id) + "/" + job_files::progress);
    const auto w = work_.find(r.job.id);
    const double work = w == work_.end() ? NAN : w->second;
    if (progress && (*progress)["eta_seconds"].is_number() && (*progress)["eta_seconds"].get<double>() >= 0) {
      remaining += (*progress)["eta_seconds"].get<double>();
      const auto st = step_seconds_.find(r.job.id);
      if ((*progress)["steps_per_second"].is_number() && st != step_seconds_.end() && std::isfinite(st->second)) {
        progress_speed += (*progress)["steps_per_second"].get<double>() * st->second;
        ++progress_jobs;
      }
    } else {
      pending_estimate.emplace_back(work, &r);
    }
  }
  if (!std::isfinite(speed) && progress_jobs > 0) speed = progress_speed / progress_jobs;
  if (!std::isfinite(speed)) speed = 1.0;  // the cost model's prediction
  for (const auto& [work, r] : pending_estimate) {
    if (!std::isfinite(work)) known = false;
    else remaining += std::max(0.0, work / speed - (now - r->started));
  }
  for (const std::string& id : queue_) {
    const auto w = work_.find(id);
    if (w == work_.end() || !std::isfinite(w->second)) known = false;
    else remaining += w->second / speed;
  }
  if (!known) return "?";
  return duration_text(remaining / std::max(1, opt_.concurrent_jobs));
}

void Scheduler::print_progress(bool force) {
  if (!opt_.progress) return;
  const double now = monotonic_seconds();
  if (!force && now - last_progress_ < opt_.progress_every_seconds) return;
  last_progress_ = now;
  const StateCounts c = store_.counts(spec_.name);
  log() << "[campaign " << spec_.name << "] " << c.get(job_state::done) << "/" << c.total << " done, "
        << c.get(job_state::running) << " running, " << c.get(job_state::failed) << " failed, "
        << c.get(job_state::pending) << " pending  elapsed " << duration_text(now - start_time_) << "  ETA "
        << (stop_signal_ ? "stopped" : running_.empty() && queue_.empty() ? "done" : eta_text()) << std::endl;
}

RunReport Scheduler::run() {
  start_time_ = monotonic_seconds();
  features_ = probe_engine(opt_.executable);
  const BlockedSignals blocked;
  const sigset_t waited = scheduler_signals();

  const std::vector<JobRow> unfinished = store_.unfinished_jobs(spec_.name);
  for (const JobRow& row : unfinished) unfinished_[row.id] = row;
  {
    // Predicted wall seconds of each job and of one of its steps (the cost model: calibrated on
    // this machine, else the reference machine's), so the ETA is known before any job reports.
    const CostModel model = CostModel::load();
    std::map<std::string, std::pair<double, double>> point;  // predicted wall seconds, per step
    for (const auto& [sp, stored] : store_.unfinished_state_points(spec_.name)) {
      nlohmann::json scene = stored;
      scene["threads"] = opt_.threads_per_job;
      const auto c = predict_cost(model, scene);
      const nlohmann::json* n = find_path(scene, "particles.count");
      point[sp] = c && n && n->is_number()
                      ? std::pair{c->wall_seconds, 1e-9 * n->get<double>() * c->ns_per_particle_step / opt_.threads_per_job}
                      : std::pair<double, double>{NAN, NAN};
    }
    for (const JobRow& row : unfinished) {
      const auto it = point.find(row.state_point_id);
      work_[row.id] = it == point.end() ? NAN : it->second.first;
      step_seconds_[row.id] = it == point.end() ? NAN : it->second.second;
    }
  }
  const Recovery first = recover_stale();
  for (const JobRow& row : unfinished) {
    const auto it = unfinished_.find(row.id);
    if (it == unfinished_.end()) continue;  // recovered as done
    const JobRow& r = it->second;
    if (r.state == job_state::pending || (r.state == job_state::failed && r.attempts < opt_.max_attempts))
      queue_.push_back(r.id);
  }
  if (opt_.progress) {
    const StateCounts c = store_.counts(spec_.name);
    log() << "[campaign " << spec_.name << "] " << c.total << " jobs: " << c.get(job_state::done) << " done, "
          << queue_.size() << " to run";
    const auto exhausted = std::count_if(unfinished_.begin(), unfinished_.end(), [&](const auto& j) {
      return j.second.state == job_state::failed && j.second.attempts >= opt_.max_attempts;
    });
    if (exhausted > 0)
      log() << ", " << exhausted << " failed " << opt_.max_attempts << " times (not retried: see grains campaign status)";
    if (first.elsewhere) log() << ", " << first.elsewhere << " held by another campaign process";
    log() << "; " << opt_.concurrent_jobs << " at a time x " << opt_.threads_per_job << " thread"
          << (opt_.threads_per_job > 1 ? "s" : "") << (features_.resume ? "" : " (this grains cannot resume runs yet)")
          << "\n  store " << store_.path() << " (" << store_.journal_mode() << " journal), job directories "
          << store_.jobs_dir() << "/" << std::endl;
  }

  std::vector<std::string> deferred;  // their job lock was busy
  double last_recovery = monotonic_seconds();
  int waiting_for = first.busy;
  while (true) {
    if (!stop_signal_) {
      while (static_cast<int>(running_.size()) < opt_.concurrent_jobs && !queue_.empty()) {
        const std::string id = queue_.front();
        queue_.pop_front();
        const auto it = unfinished_.find(id);
        if (it == unfinished_.end()) continue;
        if (start_job(it->second) == Start::Busy) deferred.push_back(id);
      }
      const double now = monotonic_seconds();
      if (static_cast<int>(running_.size()) < opt_.concurrent_jobs && queue_.empty() &&
          (running_.empty() || now - last_recovery >= 1.0)) {
        last_recovery = now;
        const Recovery rec = recover_stale();
        waiting_for = rec.busy;
        queue_.insert(queue_.end(), rec.requeue.begin(), rec.requeue.end());
        for (const std::string& id : deferred) {
          const std::optional<JobRow> row = store_.job(id);
          if (row && (row->state == job_state::pending || (row->state == job_state::failed && row->attempts < opt_.max_attempts))) {
            unfinished_[id] = *row;
            queue_.push_back(id);
            ++waiting_for;
          }
        }
        deferred.clear();
        if (!queue_.empty() && running_.empty() && waiting_for == 0) continue;
      }
    }
    if (running_.empty()) {
      if (stop_signal_) break;
      if (queue_.empty() && waiting_for == 0) break;
      // Only runs left by a dead campaign process are in the way: wait for them to exit.
      timespec pause{0, 250'000'000};
      siginfo_t info;
      const int sig = sigtimedwait(&waited, &info, &pause);
      if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) stop_signal_ = sig == SIGINT ? SIGINT : SIGTERM;
      last_recovery = 0;
      continue;
    }
    timespec timeout{0, 500'000'000};
    siginfo_t info;
    const int sig = sigtimedwait(&waited, &info, &timeout);
    if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) {
      // A second signal kills the running jobs, but not one that comes within a second of the
      // first: `timeout` (and some job managers) deliver one stop twice, to the process and to
      // its process group, and the runs must be given the time to write their checkpoints.
      const bool repeat = stop_signal_ && monotonic_seconds() - stop_time_ < 1.0;
      if (repeat) {
        // the same stop, delivered twice
      } else if (!stop_signal_) {
        stop_signal_ = sig == SIGINT ? SIGINT : SIGTERM;
        stop_time_ = monotonic_seconds();
        log() << "[campaign " << spec_.name << "] " << (sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP")
              << ": stopping; " << running_.size() << " running job" << (running_.size() == 1 ? "" : "s")
              << " checkpoint and stop (signal again to kill them)" << std::endl;
        stop_children(stop_signal_);
      } else {
        log() << "[campaign " << spec_.name << "] killing the running jobs" << std::endl;
        stop_children(SIGKILL);
      }
    }
    reap();
    print_progress(false);
  }
  reap();
  report_.stop_signal = stop_signal_;
  report_.counts = store_.counts(spec_.name);
  report_.wall_seconds = monotonic_seconds() - start_time_;
  print_progress(true);
  return report_;
}

}  // namespace grains::campaign
