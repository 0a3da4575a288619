#pragma once
// The campaign store: one SQLite database, the single source of truth. Only the campaign
// process writes it (WAL journal where the file system allows). "done" is a postcondition:
// a job's state becomes done in the same transaction that stores its results, so the two
// cannot disagree. The schema and views are documented in docs/campaign.md.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "campaign/campaign_spec.hpp"
#include "campaign/job_outputs.hpp"
#include "campaign/process_identity.hpp"
#include "campaign/sqlite_db.hpp"

namespace grains::campaign {

inline constexpr int kStoreSchemaVersion = 1;

// Job states. A job is done when its results are stored; running while a campaign process
// holds it; failed when its last run failed (retried while attempts < max_attempts).
namespace job_state {
inline constexpr const char* pending = "pending";
inline constexpr const char* running = "running";
inline constexpr const char* done = "done";
inline constexpr const char* failed = "failed";
}  // namespace job_state

struct RegisterReport {
  std::size_t jobs = 0;   // in the campaign
  std::size_t added = 0;  // new in the store
};

struct StateCounts {
  std::map<std::string, std::int64_t> by_state;  // pending, running, done, failed
  std::int64_t total = 0;
  std::int64_t get(const std::string& s) const {
    const auto it = by_state.find(s);
    return it == by_state.end() ? 0 : it->second;
  }
};

struct JobRow {
  std::string id, state_point_id, state;
  std::uint64_t seed = 0;
  int attempts = 0;
  nlohmann::json parameters;
  std::optional<std::string> error;
};
// The job's grid point and seed in one line, e.g. "sigma_yy=0.001 shear_rate=0.01 seed=2".
std::string point_text(const JobRow& row);

struct ClaimedJob {
  std::string id;
  int run = 0;  // job_runs.run of this start
};

struct HeldJob {  // a job in state running, with who holds it
  std::string id;
  ProcessIdentity owner;
  long child_pid = 0;
};

class Store {
 public:
  enum class Access { Read, Write };
  // Write: creates the database (and its directory) when missing and migrates it.
  Store(const std::string& path, Access access);

  Database& db() { return db_; }
  const std::string& path() const { return path_; }
  std::string journal_mode() { return db_.scalar_text("PRAGMA journal_mode").value_or(""); }
  // Job directories live next to the database: results/fig1.sqlite -> results/fig1.jobs/<id>/.
  std::string jobs_dir() const;
  std::string job_dir(const std::string& id) const { return jobs_dir() + "/" + id; }

  // Adds the campaign and its new jobs (existing jobs are never changed) and makes the
  // campaign's job list the given one. Idempotent.
  RegisterReport register_campaign(const CampaignSpec& spec, const std::vector<Job>& jobs);
  // The same for every job of the spec, made one at a time (for_each_job): 10^5 jobs in a few
  // seconds and without holding their scenes.
  RegisterReport register_campaign(const CampaignSpec& spec);
  std::vector<std::string> campaign_names();
  std::optional<nlohmann::json> campaign_spec(const std::string& name);

  // Jobs of the campaign that are not done, in run order.
  std::vector<JobRow> unfinished_jobs(const std::string& campaign);
  std::optional<JobRow> job(const std::string& id);
  // The scene (without seed) of each state point of a campaign's unfinished jobs.
  std::map<std::string, nlohmann::json> unfinished_state_points(const std::string& campaign);
  // The identity scene of a job (its state point's scene with its seed).
  nlohmann::json job_scene(const std::string& id);

  // Done jobs (id, seed, summary.json as stored), of one campaign or all, in job-id order.
  struct StoredSummary {
    std::string id;
    std::uint64_t seed = 0;
    nlohmann::json summary;
  };
  std::vector<StoredSummary> done_summaries(const std::optional<std::string>& campaign = std::nullopt);
  // Replaces a done job's stored summary.json (job_summaries.summary; its results rows stay).
  void replace_summary(const std::string& job_id, const nlohmann::json& summary);

  // Atomically takes a pending job, or a failed one with attempts < max_attempts, for `owner`
  // and opens its job_runs row. nullopt when another process has it or it is finished.
  std::optional<ClaimedJob> claim(const std::string& id, const ProcessIdentity& owner, int max_attempts, bool resumed);
  void set_child(const ClaimedJob& job, long child_pid);

  // Ends a run. Each applies only while `owner` still holds the job; false otherwise.
  bool finish_done(const ClaimedJob& job, const ProcessIdentity& owner, const nlohmann::json& summary,
                   const Timeseries& timeseries, const std::string& timeseries_mode);
  bool finish_failed(const ClaimedJob& job, const ProcessIdentity& owner, int exit_code, const std::string& error);
  bool finish_interrupted(const ClaimedJob& job, const ProcessIdentity& owner, std::optional<int> exit_code,
                          const std::string& note = "");

  // Jobs in state running (any campaign), for stale-claim recovery.
  std::vector<HeldJob> held_jobs();
  // Takes over a job whose holder is gone; the open run becomes "abandoned". It can then be
  // finished by `owner` (when its outputs are complete) or put back with release().
  std::optional<ClaimedJob> take_over(const HeldJob& held, const ProcessIdentity& owner);
  // Back to pending without counting an attempt (the run is marked `outcome`, with `note` as
  // its error text: why a checkpoint was refused, say).
  void release(const ClaimedJob& job, const ProcessIdentity& owner, const std::string& outcome,
               std::optional<int> exit_code = std::nullopt, const std::string& note = "");

  // The open run of a job in state running (its job_runs row), and whether it resumed.
  std::optional<ClaimedJob> open_run(const std::string& id, bool* resumed = nullptr);
  // The same for every job with an open run, in one query: id -> (run, resumed).
  std::map<std::string, std::pair<int, bool>> open_runs();
  // finish_interrupted for many runs in one transaction (statements prepared once); returns
  // how many were still held by their owner.
  struct InterruptedRun {
    ClaimedJob job;
    ProcessIdentity owner;
    std::optional<int> exit_code;
    std::string note;
  };
  std::size_t finish_interrupted(const std::vector<InterruptedRun>& runs);

  // SLURM submissions (campaign/slurm.hpp). new_submission opens the row (array_job_id NULL);
  // claim_for_submission claims every job for its task's owner in one transaction, or none
  // (InputError naming the job when one is no longer pending); drop_submission removes a row
  // whose sbatch failed.
  struct TaskJob {
    std::string id;
    int task = 0;
    bool resumed = false;
  };
  long new_submission(const std::string& campaign, std::size_t tasks, std::size_t jobs, const std::string& script);
  void claim_for_submission(long submission, long array_job_id, const std::vector<TaskJob>& jobs, int max_attempts,
                            ProcessIdentity (*owner_of)(long array_job_id, int task));
  void drop_submission(long submission);

  StateCounts counts(const std::optional<std::string>& campaign);
  // Failed jobs, most recent first (at most `limit`), and their number.
  std::vector<JobRow> failures(const std::optional<std::string>& campaign, std::size_t limit);

 private:
  void create_schema();
  RegisterReport register_jobs(const CampaignSpec& spec,
                               const std::function<void(const std::function<void(Job&&)>&)>& jobs);
  void ensure_timeseries_columns(const std::vector<std::string>& names);
  // The job directory's profiles_y.csv / profiles_z.csv into the profiles table (same row
  // selection as the time series), inside finish_done's transaction.
  void store_profiles(const std::string& job_id, const std::string& timeseries_mode);

  std::string path_;
  Database db_;
  std::vector<std::string> timeseries_columns_;
};

// Column name for a timeseries.csv header entry: lower-case letters, digits and '_'.
std::string timeseries_column_name(const std::string& header);

}  // namespace grains::campaign
