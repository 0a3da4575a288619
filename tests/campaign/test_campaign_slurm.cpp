// The SLURM back end's parts that need no cluster: sbatch --time forms, all-or-nothing claims
// for a submission, the causes collect names, and the batch script itself, run by bash as an
// array task would be (its jobs run, their exit status is recorded; the time-limit warning
// SIGUSR1 or scancel's SIGTERM to the task's shell reaches the run, which checkpoints, and is
// recorded). The whole path against a real slurmctld + slurmd is scripts/slurm_test.sh.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "campaign/campaign_spec.hpp"
#include "campaign/job_directory.hpp"
#include "campaign/job_identity.hpp"
#include "campaign/slurm.hpp"
#include "campaign/store.hpp"
#include "campaign_support.hpp"
#include "core/error.hpp"

namespace grains::campaign {
namespace {

namespace fs = std::filesystem;
using testing::ScratchDir;
using testing::read_text;
using testing::tiny_campaign;

TEST(SlurmSubmit, TimeLimitTakesEverySbatchFormAndNamesTheFieldOtherwise) {
  EXPECT_EQ(slurm_time_seconds("30"), 30 * 60);
  EXPECT_EQ(slurm_time_seconds("30:15"), 30 * 60 + 15);
  EXPECT_EQ(slurm_time_seconds("02:00:05"), 2 * 3600 + 5);
  EXPECT_EQ(slurm_time_seconds("1-12"), 36 * 3600);
  EXPECT_EQ(slurm_time_seconds("1-00:30"), 24 * 3600 + 30 * 60);
  EXPECT_EQ(slurm_time_seconds("2-01:02:03"), 2 * 86400 + 3600 + 120 + 3);
  for (const char* bad : {"", "1h", "1:2:3:4", "-5", "1-", "12:xx"}) {
    try {
      slurm_time_seconds(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--time"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("HH:MM:SS"), std::string::npos) << e.what();
    }
  }
}

TEST(SlurmSubmit, OwnersNameTheirArrayTask) {
  const ProcessIdentity o = slurm_owner(4711, 3);
  EXPECT_TRUE(is_slurm_owner(o));
  EXPECT_EQ(o.host, "slurm:4711_3");
  EXPECT_EQ(o.pid, 4711);
  EXPECT_EQ(o.start, "3");
  EXPECT_FALSE(is_slurm_owner(this_process()));
  EXPECT_EQ(liveness(o), Liveness::Unknown);  // a local campaign run leaves it alone
}

// The causes collect writes into an interrupted run's note (the end-to-end check,
// scripts/slurm_test.sh, sees "scancel; sacct: CANCELLED" from a real slurmdbd).
TEST(SlurmCollect, FinalAccountingStatesNameTheirCauseAndOthersNone) {
  EXPECT_EQ(slurm_state_cause("CANCELLED"), "scancel");
  EXPECT_EQ(slurm_state_cause("TIMEOUT"), "time limit");
  EXPECT_EQ(slurm_state_cause("NODE_FAIL"), "node failure");
  EXPECT_EQ(slurm_state_cause("OUT_OF_MEMORY"), "memory limit");
  EXPECT_EQ(slurm_state_cause("PREEMPTED"), "preemption");
  // A task that passed the time-limit signal on and ended by itself, a failed run, no accounting.
  EXPECT_EQ(slurm_state_cause("COMPLETED"), "");
  EXPECT_EQ(slurm_state_cause("FAILED"), "");
  EXPECT_EQ(slurm_state_cause(""), "");
  // collect's note: sacct's cause first; else the task's record of the time-limit warning.
  EXPECT_EQ(slurm_stop_cause("CANCELLED", "TERM"), "scancel; sacct: CANCELLED");
  EXPECT_EQ(slurm_stop_cause("TIMEOUT", "USR1"), "time limit; sacct: TIMEOUT");
  EXPECT_EQ(slurm_stop_cause("COMPLETED", "USR1"),
            "time limit: the task had its warning signal, sbatch --signal=B:USR1; sacct: COMPLETED");
  EXPECT_EQ(slurm_stop_cause("", "USR1"), "time limit: the task had its warning signal, sbatch --signal=B:USR1");
  EXPECT_EQ(slurm_stop_cause("COMPLETED", "TERM"), "");  // SIGTERM alone: scancel, preemption, ...
  EXPECT_EQ(slurm_stop_cause("", ""), "");
}

TEST(SlurmCollect, JobsATaskDidNotReachAreNamedFromItsStopRecord) {
  EXPECT_EQ(slurm_unrecorded_note("7_0", std::string("USR1"), "COMPLETED"),
            "SLURM task 7_0 stopped before it reached this job (time limit: the task had its warning signal, "
            "sbatch --signal=B:USR1; sacct: COMPLETED)");
  EXPECT_EQ(slurm_unrecorded_note("7_0", std::string("USR1"), ""),
            "SLURM task 7_0 stopped before it reached this job (time limit: the task had its warning signal, "
            "sbatch --signal=B:USR1)");
  // sacct's cause comes first; a TERM without one is named as the signal it was.
  EXPECT_EQ(slurm_unrecorded_note("7_0", std::string("TERM"), "CANCELLED"),
            "SLURM task 7_0 stopped before it reached this job (scancel; sacct: CANCELLED)");
  EXPECT_EQ(slurm_unrecorded_note("7_0", std::string("TERM"), "COMPLETED"),
            "SLURM task 7_0 stopped before it reached this job (SIGTERM to the task; sacct: COMPLETED)");
  // No stop record: the task ended before the run did, for a cause only sacct can name.
  EXPECT_EQ(slurm_unrecorded_note("7_0", std::nullopt, "TIMEOUT"),
            "SLURM task 7_0 ended before this run did (time limit; sacct: TIMEOUT)");
  EXPECT_EQ(slurm_unrecorded_note("7_0", std::nullopt, ""),
            "SLURM task 7_0 ended before this run did (time limit, scancel or node failure)");
  EXPECT_EQ(slurm_unrecorded_note("7_0", std::nullopt, "COMPLETED"),
            "SLURM task 7_0 ended before this run did (time limit, scancel or node failure; sacct: COMPLETED)");
}

TEST(SlurmCollect, TaskRecordsAreReadWithAndWithoutTheirSignal) {
  const std::optional<TaskExit> usr1 = parse_task_exit("143 7_0 USR1\n", "7_0");
  ASSERT_TRUE(usr1);
  EXPECT_EQ(usr1->rc, 143);
  EXPECT_EQ(usr1->signal, "USR1");
  const std::optional<TaskExit> done = parse_task_exit("0 7_1\n", "7_1");  // no signal, as before USR1
  ASSERT_TRUE(done);
  EXPECT_EQ(done->rc, 0);
  EXPECT_EQ(done->signal, "");
  EXPECT_FALSE(parse_task_exit("0 6_1\n", "7_1"));  // an earlier submission's task's record
  EXPECT_FALSE(parse_task_exit("", "7_1"));
  EXPECT_FALSE(parse_task_exit("garbage", "7_1"));
}

TEST(SlurmSubmit, ClaimsForASubmissionAreAllOrNothing) {
  ScratchDir dir("slurm");
  Store store(dir.path("c.sqlite"), Store::Access::Write);
  const CampaignSpec spec = parse_campaign(tiny_campaign("c", 1));
  const std::vector<Job> jobs = expand(spec);
  store.register_campaign(spec, jobs);
  ASSERT_EQ(jobs.size(), 4u);
  // A local campaign process holds the third job.
  ASSERT_TRUE(store.claim(jobs[2].id, this_process(), 3, false));
  std::vector<Store::TaskJob> all;
  for (std::size_t k = 0; k < jobs.size(); ++k) all.push_back({jobs[k].id, static_cast<int>(k / 2), false});
  const long sub = store.new_submission("c", 2, 4, "s.sbatch");
  EXPECT_THROW(store.claim_for_submission(sub, 99, all, 3, &slurm_owner), std::runtime_error);
  EXPECT_EQ(store.counts("c").get(job_state::pending), 3);  // none of the others was taken
  EXPECT_EQ(store.db().scalar_integer("SELECT count(*) FROM slurm_tasks"), 0);
  store.drop_submission(sub);
  EXPECT_EQ(store.db().scalar_integer("SELECT count(*) FROM slurm_submissions"), 0);

  all.erase(all.begin() + 2);
  const long sub2 = store.new_submission("c", 2, 3, "s.sbatch");
  store.claim_for_submission(sub2, 100, all, 3, &slurm_owner);
  EXPECT_EQ(store.db().scalar_integer("SELECT count(*) FROM slurm_tasks WHERE submission = " + std::to_string(sub2)), 3);
  EXPECT_EQ(store.db().scalar_integer("SELECT array_job_id FROM slurm_submissions"), 100);
  int slurm_held = 0;
  for (const HeldJob& h : store.held_jobs()) {
    if (!is_slurm_owner(h.owner)) continue;
    ++slurm_held;
    bool resumed = true;
    const auto run = store.open_run(h.id, &resumed);
    ASSERT_TRUE(run);
    EXPECT_FALSE(resumed);
    EXPECT_EQ(h.owner.pid, 100);
  }
  EXPECT_EQ(slurm_held, 3);
  EXPECT_EQ(store.db().scalar_integer("SELECT count(*) FROM job_runs WHERE runner_pid = 100 AND outcome = 'running'"), 3);
}

// Runs the batch script with bash as SLURM would start array task `task`; returns its pid.
pid_t start_task(const std::string& script, int task) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("SLURM_ARRAY_TASK_ID", std::to_string(task).c_str(), 1);
    ::setenv("SLURM_ARRAY_JOB_ID", "7", 1);
    ::execlp("bash", "bash", script.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

struct ScriptSetup {
  std::string script, jobs_dir;
  std::vector<Job> jobs;
};

// A task line's entry: "job id:seed:state point".
std::string entry(const Job& j) { return j.id + ":" + std::to_string(j.seed) + ":" + j.state_point_id; }

ScriptSetup write_script(Store& store, const ScratchDir& dir, const CampaignSpec& spec, const std::string& tasks) {
  ScriptSetup s;
  s.jobs = expand(spec);
  store.register_campaign(spec);
  s.jobs_dir = store.jobs_dir();
  const std::string points = dir.path("points");
  fs::create_directories(points);
  for (const Job& j : s.jobs) testing::write_json(points + "/" + j.state_point_id + ".json", runnable_scene(j.scene, 1));
  const std::string tasks_file = dir.path("tasks.txt");
  std::ofstream(tasks_file) << tasks;
  SlurmOptions o;
  o.executable = GRAINS_EXE;
  o.checkpoint_minutes = 5;
  s.script = dir.path("task.sbatch");
  std::ofstream(s.script) << slurm_batch_script(spec.name, tasks_file, s.jobs_dir, points, slurm_stops_dir(s.jobs_dir), dir.path("%A_%a.log"), 2, o);
  return s;
}

TEST(SlurmBatchScript, RunsItsLineOfJobsAndRecordsEachExitStatus) {
  ScratchDir dir("slurm");
  Store store(dir.path("c.sqlite"), Store::Access::Write);
  const CampaignSpec spec = parse_campaign(tiny_campaign("c", 1));
  std::vector<Job> jobs = expand(spec);
  const std::string line0 = entry(jobs[0]) + " " + entry(jobs[1]), line1 = entry(jobs[2]) + " " + entry(jobs[3]);
  ScriptSetup s = write_script(store, dir, spec, line0 + "\n" + line1 + "\n");
  const std::string script_text = read_text(s.script);
  EXPECT_NE(script_text.find("#SBATCH --array=0-1\n"), std::string::npos);
  EXPECT_NE(script_text.find("#SBATCH --signal=B:USR1@300\n"), std::string::npos);
  EXPECT_EQ(script_text.find("sqlite"), std::string::npos);  // the task never touches the store

  // A stop record of an earlier attempt of the same task (requeued) is not this attempt's.
  fs::create_directories(slurm_stops_dir(s.jobs_dir));
  std::ofstream(slurm_stops_dir(s.jobs_dir) + "/7_1") << "USR1\n";
  ASSERT_EQ(wait_exit(start_task(s.script, 1)), 0);
  for (int k : {2, 3}) {
    EXPECT_TRUE(fs::exists(store.job_dir(jobs[k].id) + "/summary.json"));
    EXPECT_EQ(read_text(store.job_dir(jobs[k].id) + "/exit_status"), "0 7_1\n");
    // The run made its scene from the state point's and the job's seed: the job's own scene.
    nlohmann::json scene = nlohmann::json::parse(read_text(store.job_dir(jobs[k].id) + "/scene.json"));
    normalize_scene(scene);
    EXPECT_EQ(job_id(scene), jobs[k].id);
  }
  for (int k : {0, 1}) EXPECT_FALSE(fs::exists(store.job_dir(jobs[k].id)));  // task 0's
  EXPECT_FALSE(read_task_stop(slurm_stops_dir(s.jobs_dir), "7_1"));  // no signal, no stop record
  // A finished job is not run again: its exit status is not rewritten.
  fs::remove(store.job_dir(jobs[2].id) + "/exit_status");
  ASSERT_EQ(wait_exit(start_task(s.script, 1)), 0);
  EXPECT_FALSE(fs::exists(store.job_dir(jobs[2].id) + "/exit_status"));

  // What the task left ingests like a local run's.
  std::vector<Store::TaskJob> tj = {{jobs[2].id, 1, false}, {jobs[3].id, 1, false}};
  const long sub = store.new_submission("c", 2, 2, s.script);
  store.claim_for_submission(sub, 7, tj, 3, &slurm_owner);
  std::string why;
  const auto run = store.open_run(jobs[3].id);
  ASSERT_TRUE(run);
  EXPECT_TRUE(ingest_job_directory(store, *run, slurm_owner(7, 1), "measured", why)) << why;
  EXPECT_EQ(store.job(jobs[3].id)->state, job_state::done);
}

// What the time-limit warning (sbatch --signal=B:USR1@S) and scancel (SIGTERM) do: the task shell
// passes SIGTERM on, the run checkpoints, the task stops, and its record names the signal.
void signal_stops_the_task_and_checkpoints(int sig, const std::string& name) {
  ScratchDir dir("slurm");
  Store store(dir.path("c.sqlite"), Store::Access::Write);
  const CampaignSpec spec = parse_campaign(tiny_campaign("c", 1, 400.0, {0.001}));  // a run of about 20 s
  const std::vector<Job> jobs = expand(spec);
  ScriptSetup s = write_script(store, dir, spec, entry(jobs[0]) + " " + entry(jobs[1]) + "\n\n");
  const pid_t task = start_task(s.script, 0);
  const std::string d = store.job_dir(jobs[0].id);
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(d + "/progress.json") && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(d + "/progress.json")) << "the run did not start";
  ::kill(task, sig);  // only the batch shell is signalled, as sbatch --signal=B: does
  EXPECT_EQ(wait_exit(task), 0);
  EXPECT_EQ(read_text(d + "/exit_status"), "143 7_0 " + name + "\n");  // stopped by SIGTERM, after its checkpoint
  EXPECT_TRUE(fs::exists(d + "/checkpoint.bin"));
  EXPECT_FALSE(fs::exists(d + "/summary.json"));
  EXPECT_FALSE(fs::exists(store.job_dir(jobs[1].id) + "/exit_status"));  // the task stopped, not reached
  // ... and its stop record says which signal stopped it, for the job it did not reach.
  EXPECT_EQ(read_task_stop(slurm_stops_dir(s.jobs_dir), "7_0"), std::optional<std::string>(name));
  EXPECT_FALSE(read_task_stop(slurm_stops_dir(s.jobs_dir), "7_1"));
  EXPECT_TRUE(can_resume(d));
}

TEST(SlurmBatchScript, TimeLimitWarningToTheTaskShellCheckpointsTheRunAndIsRecorded) {
  signal_stops_the_task_and_checkpoints(SIGUSR1, "USR1");
}

TEST(SlurmBatchScript, SigtermToTheTaskShellCheckpointsTheRun) { signal_stops_the_task_and_checkpoints(SIGTERM, "TERM"); }

}  // namespace
}  // namespace grains::campaign

namespace grains::campaign {
namespace {

TEST(SlurmBatchScript, RunSeedOptionIsTheRunOfTheSceneWithThatSeed) {
  // What an array task relies on: `grains run POINT --seed S` is the run of POINT with seed S.
  ScratchDir dir("slurm");
  nlohmann::json scene = testing::tiny_scene();
  scene["particles"]["seed"] = 1;
  testing::write_json(dir.path("point.json"), scene);
  scene["particles"]["seed"] = 5;
  testing::write_json(dir.path("seed5.json"), scene);
  ASSERT_EQ(testing::run_grains({"run", dir.path("point.json"), "--seed", "5", "--out", dir.path("a"), "-q"}, dir.path("a")), 0);
  ASSERT_EQ(testing::run_grains({"run", dir.path("seed5.json"), "--out", dir.path("b"), "-q"}, dir.path("b")), 0);
  const nlohmann::json a = nlohmann::json::parse(read_text(dir.path("a/summary.json")));
  const nlohmann::json b = nlohmann::json::parse(read_text(dir.path("b/summary.json")));
  EXPECT_EQ(a["scene"]["particles"]["seed"], 5);
  for (const char* q : {"mu", "phi", "sigma_xy", "z"}) EXPECT_EQ(a[q]["mean"], b[q]["mean"]) << q;
  std::string err;
  EXPECT_EQ(testing::run_grains({"run", "--resume", dir.path("a"), "--seed", "5"}, dir.path("c"), nullptr, &err), 2);
  EXPECT_NE(err.find("--seed"), std::string::npos) << err;
}

}  // namespace
}  // namespace grains::campaign
