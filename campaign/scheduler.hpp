#pragma once
// Runs a campaign's unfinished jobs as child processes, P at a time with T threads each
// (P x T <= cores), with retries, recovery of jobs whose campaign process died, a progress
// line with an ETA, and a clean stop on SIGINT/SIGTERM (running jobs are signalled so they
// checkpoint; their runs are recorded as interrupted and resume next time). Running the same
// campaign again is the resume.
#include <deque>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "campaign/campaign_spec.hpp"
#include "campaign/job_process.hpp"
#include "campaign/store.hpp"

namespace grains::campaign {

// What `grains run` on this build understands beyond a plain run (grains run --help).
struct EngineFeatures {
  bool resume = false;              // --resume DIR
  bool progress_file = false;       // --progress-file F
  bool checkpoint_minutes = false;  // --checkpoint-minutes M
};
EngineFeatures probe_engine(const std::string& executable);


struct ResourceOverrides {  // from the command line
  std::optional<int> concurrent_jobs, threads_per_job, max_attempts;
};

struct SchedulerOptions {
  std::string executable;        // the grains executable
  int concurrent_jobs = 1;
  int threads_per_job = 1;
  int max_attempts = 3;
  double checkpoint_minutes = 5;
  std::string timeseries_mode = "measured";
  bool progress = true;          // progress lines on the log stream
  double progress_every_seconds = 5;
  std::ostream* log = nullptr;   // default std::cerr
  // Hosts whose campaign processes are known to be gone (the machine crashed or was switched
  // off): their jobs are taken over like those of a dead process on this host. A process on
  // another host cannot be checked, so without this its jobs stay held.
  std::vector<std::string> hosts_gone;
};

// The spec's resources with the overrides; InputError naming the field when jobs x threads
// exceeds `cores`.
SchedulerOptions scheduler_options(const CampaignSpec& spec, const ResourceOverrides& overrides, int cores);

struct RunReport {
  StateCounts counts;            // the campaign's jobs at the end
  int started = 0, finished = 0, failed_runs = 0, recovered = 0;
  int stop_signal = 0;           // SIGINT/SIGTERM that stopped the run, else 0
  double wall_seconds = 0;
  int exit_code() const;         // 0 all done, 1 failures left, 128 + signal when stopped
};

class Scheduler {
 public:
  Scheduler(Store& store, const CampaignSpec& spec, SchedulerOptions options);
  ~Scheduler();  // signals and reaps children left by an exception
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  RunReport run();

 private:
  struct Running {
    ClaimedJob job;
    DirectoryLock lock;
    pid_t pid = 0;
    bool resumed = false;
    double started = 0;  // monotonic seconds
  };
  enum class Start { Started, Ingested, Skipped, Busy };

  Start start_job(const JobRow& row);
  void handle_exit(Running& r, const ExitStatus& status);
  bool ingest_if_complete(const ClaimedJob& job, std::string& why_not);  // the job directory of the store
  struct Recovery {
    std::vector<std::string> requeue;
    int busy = 0;           // holder gone but its run still exiting (the job lock is held)
    int elsewhere = 0;      // held by a live campaign process (or one on another host)
  };
  Recovery recover_stale();
  void stop_children(int signal);
  void reap();
  void print_progress(bool force);
  std::string eta_text() const;
  std::ostream& log() const;

  Store& store_;
  const CampaignSpec& spec_;
  SchedulerOptions opt_;
  EngineFeatures features_;
  ProcessIdentity owner_;
  std::map<pid_t, Running> running_;
  std::map<std::string, JobRow> unfinished_;  // this campaign's jobs not done, by id
  std::deque<std::string> queue_;             // ids to start, front first
  std::map<std::string, double> work_;          // predicted wall seconds of each unfinished job (cost model)
  std::map<std::string, double> step_seconds_;  // and of one of its time steps
  double finished_work_ = 0, finished_seconds_ = 0;  // of the fresh runs that finished here
  RunReport report_;
  int stop_signal_ = 0;
  double stop_time_ = 0;  // monotonic seconds of the first stop signal
  double last_progress_ = -1e9;
  double start_time_ = 0;
};

}  // namespace grains::campaign
