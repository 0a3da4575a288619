#pragma once
// Campaigns on a SLURM cluster: each unfinished job runs as `grains run` inside a task of an
// sbatch job array, in its job directory on the shared file system, exactly as the local
// scheduler runs it. The compute nodes never open the store: the submitting side is its one
// writer. `submit` claims the jobs it submits for their tasks (owner_host 'slurm:<id>_<task>');
// `collect` asks squeue which tasks are still queued or running and ingests what the others
// left: done (summary.json), failed (the exit status the task recorded, with stderr's tail,
// counted as an attempt) or interrupted (time limit, scancel, node failure: back to pending,
// to resume from its checkpoint at the next submit). docs/cluster.md.
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "campaign/campaign_spec.hpp"
#include "campaign/process_identity.hpp"
#include "campaign/store.hpp"

namespace grains::campaign {

struct SlurmOptions {
  std::string partition, account;
  std::string time_limit;             // sbatch --time (D-HH:MM:SS, HH:MM:SS, MM:SS, MM, ...); "" = the partition's
  std::vector<std::string> sbatch_args;  // more sbatch options, passed as given
  int jobs_per_task = 1;
  int threads_per_job = 1;            // --cpus-per-task
  int max_running = 0;                // array throttle (%N); 0: none
  int signal_seconds = 300;           // SIGUSR1 to the task this long before the time limit, to checkpoint
  double checkpoint_minutes = 5;
  int max_attempts = 3;
  std::string executable;             // grains, as the compute nodes reach it
  bool dry_run = false;               // write and print the script; submit nothing, claim nothing
};

// Seconds of an sbatch --time value; InputError naming --time and the allowed forms.
long slurm_time_seconds(const std::string& text);

// Who holds a job while a SLURM task runs it.
ProcessIdentity slurm_owner(long array_job_id, int task);
bool is_slurm_owner(const ProcessIdentity& owner);

struct CollectReport {
  int done = 0, failed = 0, interrupted = 0, refused_checkpoints = 0;
  int queued = 0, running = 0;  // tasks' jobs still with SLURM
};

struct SubmitReport {
  CollectReport collected;        // what the collect before the submission found
  std::size_t jobs = 0, tasks = 0;
  std::vector<long> array_job_ids;
  std::vector<std::string> scripts;
};

// Where the array tasks of a store (its jobs directory) leave their stop records: a task that a
// signal stopped writes the signal's name (USR1, TERM, INT) into <stops dir>/<array job id>_<task>,
// so collect can name what stopped it for the jobs of its line that it had not reached.
std::string slurm_stops_dir(const std::string& jobs_dir);
// The stop record of a task ("7_0"): the signal's name, nullopt when the task left none.
std::optional<std::string> read_task_stop(const std::string& stops_dir, const std::string& task);

// The batch script of one array (exposed for tests and --dry-run).
// tasks_file: one line per array task, "job id:seed:state point" per job; points_dir: the
// runnable scene of each state point, <state point id>.json; stops_dir: slurm_stops_dir.
std::string slurm_batch_script(const std::string& campaign, const std::string& tasks_file, const std::string& jobs_dir,
                               const std::string& points_dir, const std::string& stops_dir, const std::string& log_pattern,
                               std::size_t tasks, const SlurmOptions& o);

SubmitReport submit_to_slurm(Store& store, const CampaignSpec& spec, const SlurmOptions& options, std::ostream& log);
CollectReport collect_from_slurm(Store& store, const CampaignSpec& spec, std::ostream* log);

// squeue's states of this user's array tasks: (array job id, task) -> PENDING, RUNNING, ...
// Throws std::runtime_error with squeue's message when it cannot answer.
std::map<std::pair<long, int>, std::string> slurm_queue();
// Whether an sacct state is final: RUNNING, PENDING, COMPLETING (and "") are not; slurmctld
// reports to slurmdbd asynchronously, so a task that left the queue may read RUNNING a moment.
bool slurm_state_final(const std::string& state);
// What a final sacct state says stopped a task ("CANCELLED": "scancel", "TIMEOUT": "time
// limit", ...); "" for states that name no cause (COMPLETED, FAILED) or are not final.
std::string slurm_state_cause(const std::string& state);
// A task's record of a job's run, its exit_status file: "<exit status> <array job id>_<task>[
// <signal>]", the signal being the first the task shell had while the run was going (USR1: the
// time-limit warning; TERM; INT). nullopt when the record is not the given task's (one left by an
// earlier submission's task does not count) or cannot be read.
struct TaskExit {
  int rc = 0;
  std::string signal;
};
std::optional<TaskExit> parse_task_exit(const std::string& text, const std::string& task);
// What stopped a run, for collect's note: sacct's cause with its state ("scancel; sacct:
// CANCELLED"), else the time limit when the task recorded its warning signal (USR1, from
// sbatch --signal=B:USR1@S); "" when neither says.
std::string slurm_stop_cause(const std::string& state, const std::string& task_signal);
// Collect's note for a job of a task's line that has no record of its run: with the task's stop
// record, the task stopped before it reached the job (and the signal or sacct names why); without
// one, the task ended before the run did (killed at the limit, a node failure...), and sacct's
// final state names the cause where it can, else the note lists the possible ones.
std::string slurm_unrecorded_note(const std::string& task, const std::optional<std::string>& task_stop,
                                  const std::string& state);
// sacct's final states of the given array jobs' tasks, or nullopt when accounting is off.
std::optional<std::map<std::pair<long, int>, std::string>> slurm_accounting(const std::vector<long>& array_job_ids);

}  // namespace grains::campaign
