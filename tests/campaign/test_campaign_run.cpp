// `grains campaign run|status|expand` and `grains query` as a user runs them: running again
// is the resume (nothing new runs), extending an axis runs only the new jobs, failures are
// retried up to the limit with their error kept, and jobs left running by a process that no
// longer exists are recovered, and those of a host named gone; summaries of an older drift
// test are tested again from the jobs' time series.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>

#include "campaign/campaign_spec.hpp"
#include "campaign/store.hpp"
#include "campaign_support.hpp"

namespace grains::campaign {
namespace {

using testing::rows;
using testing::run_grains;
using testing::ScratchDir;
using testing::tiny_campaign;
using testing::write_json;

std::int64_t count(const std::string& db_path, const std::string& sql) {
  Database db(db_path, Database::Mode::ReadOnly);
  return db.scalar_integer(sql);
}

TEST(CampaignRun, RunningAgainRunsNothingAndExtendingRunsOnlyTheNewJobs) {
  ScratchDir dir("run");
  const std::string c = write_json(dir.path("c.json"), tiny_campaign("again", 2));
  const std::string db = dir.path("results/again.sqlite");
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--quiet"}, dir.path("1"), &out, &err), 0) << out << err;
  EXPECT_NE(out.find("8/8 jobs done (8 runs started"), std::string::npos) << out;
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs"), 8);
  EXPECT_TRUE(std::filesystem::exists(dir.path("results/again.jobs")));

  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--quiet"}, dir.path("2"), &out, &err), 0) << err;
  EXPECT_NE(out.find("8/8 jobs done (0 runs started"), std::string::npos) << out;
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs"), 8);

  write_json(c, tiny_campaign("again", 2, 0.05, {0.005, 0.01, 0.02}));
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--quiet"}, dir.path("3"), &out, &err), 0) << err;
  EXPECT_NE(out.find("12/12 jobs done (4 runs started"), std::string::npos) << out;
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs"), 12);
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs WHERE outcome = 'done'"), 12);

  ASSERT_EQ(run_grains({"campaign", "status", c, "--db", db}, dir.path("4"), &out, &err), 0) << err;
  EXPECT_NE(out.find("12 jobs"), std::string::npos) << out;
  EXPECT_NE(out.find("done  running  pending  failed  total"), std::string::npos) << out;
  ASSERT_EQ(run_grains({"campaign", "status", db}, dir.path("5"), &out, &err), 0) << err;
  EXPECT_NE(out.find("campaign again in " + db + ": 12 jobs"), std::string::npos) << out;
  ASSERT_EQ(run_grains({"campaign", "expand", c}, dir.path("6"), &out, &err), 0) << err;
  EXPECT_NE(out.find("12 jobs (6 state points x 2 seeds)"), std::string::npos) << out;
  ASSERT_EQ(run_grains({"query", db, "--ensemble", "--format", "csv", "--where", "shear_rate=0.02"}, dir.path("7"), &out, &err), 0) << err;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 3) << out;  // header + phi 0.56, 0.58
  EXPECT_EQ(out.rfind("phi,shear_rate,n,mu,mu_stderr,I,I_stderr", 0), 0u) << out;
  // Options before the database, each --where and --columns taking one value.
  ASSERT_EQ(run_grains({"query", "--columns", "shear_rate,mu", "--where", "seed=1", db, "--where", "phi=0.56"}, dir.path("7b"), &out, &err), 0) << err;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 2 + 3) << out;
  // Bad input is exit 2 with the field named.
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--jobs", "1000"}, dir.path("7c"), &out, &err), 2);
  EXPECT_NE(err.find("--jobs: 1000 jobs x 1 threads"), std::string::npos) << err;
  ASSERT_EQ(run_grains({"query", db, "--columns", "nope"}, dir.path("8"), &out, &err), 2);
  EXPECT_NE(err.find("'nope': unknown name"), std::string::npos) << err;
  nlohmann::json bad = tiny_campaign("again");
  bad["axes"][0]["values"] = {0.58, 0.8};
  write_json(dir.path("bad.json"), bad);
  ASSERT_EQ(run_grains({"campaign", "run", dir.path("bad.json"), "--db", db}, dir.path("9"), &out, &err), 2);
  EXPECT_NE(err.find("campaign.axes[0].values[1] (protocol.phi = 0.8)"), std::string::npos) << err;
  EXPECT_EQ(count(db, "SELECT count(*) FROM jobs"), 12) << "a bad campaign adds nothing";
}

TEST(CampaignRun, FailedJobsAreRetriedUpToTheLimitAndKeepTheirError) {
  ScratchDir dir("run");
  nlohmann::json doc = tiny_campaign("fails", 1);
  // The second grid point shears by a whole strain unit per step: it goes unstable at once.
  doc["axes"] = {{{"zip",
                   {{{"path", "protocol.shear_rate"}, {"values", {0.01, 10.0}}},
                    {{"path", "run.sample_every_strain"}, {"values", {0.005, 1.0}}},
                    {{"path", "run.transient_strain"}, {"values", {0.02, 1.0}}},
                    {{"path", "run.measure_strain"}, {"values", {0.05, 2.0}}}}}}};
  const std::string c = write_json(dir.path("c.json"), doc);
  const std::string db = dir.path("fails.sqlite");
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--max-attempts", "2"}, dir.path("1"), &out, &err), 1) << out << err;
  EXPECT_NE(out.find("1/2 jobs done, 1 failed (3 runs started"), std::string::npos) << out;
  EXPECT_NE(err.find("failed: exit code 3 (attempt 1 of 2, will retry)"), std::string::npos) << err;
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs WHERE outcome = 'failed' AND exit_code = 3 AND error LIKE '%unstable%'"), 2);
  EXPECT_EQ(count(db, "SELECT attempts FROM jobs WHERE state = 'failed' AND error LIKE 'exit code 3%unstable%'"), 2);

  ASSERT_EQ(run_grains({"campaign", "status", c, "--db", db}, dir.path("2"), &out, &err), 0) << err;
  EXPECT_NE(out.find("failed (fails): 1 job"), std::string::npos) << out;
  EXPECT_NE(out.find("shear_rate=10.0 measure_strain=2.0 sample_every_strain=1.0 transient_strain=1.0 seed=1  attempts 2"), std::string::npos) << out;
  EXPECT_NE(out.find("unstable"), std::string::npos) << out;

  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--max-attempts", "2", "-q"}, dir.path("3"), &out, &err), 1);
  EXPECT_NE(out.find("(0 runs started"), std::string::npos) << "not retried past the limit: " << out;
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--max-attempts", "3", "-q"}, dir.path("4"), &out, &err), 1);
  EXPECT_NE(out.find("(1 runs started"), std::string::npos) << out;
  EXPECT_EQ(count(db, "SELECT max(attempts) FROM jobs"), 3);
}

TEST(CampaignRun, RecoversJobsLeftRunningByAProcessThatNoLongerExists) {
  ScratchDir dir("run");
  const nlohmann::json doc = tiny_campaign("orphan", 1);
  const std::string c = write_json(dir.path("c.json"), doc);
  const std::string db = dir.path("orphan.sqlite");
  std::string stale_id;
  {
    const CampaignSpec spec = parse_campaign(doc);
    const std::vector<Job> jobs = expand(spec);
    Store store(db, Store::Access::Write);
    store.register_campaign(spec, jobs);
    const pid_t pid = ::fork();  // a campaign process that claims a job and dies
    if (pid == 0) {
      Store child(db, Store::Access::Write);
      ::_exit(child.claim(jobs[2].id, this_process(), 3, false) ? 0 : 1);
    }
    int st = 0;
    ::waitpid(pid, &st, 0);
    ASSERT_EQ(WEXITSTATUS(st), 0);
    stale_id = jobs[2].id;
    ASSERT_EQ(store.job(stale_id)->state, job_state::running);
  }
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "status", c, "--db", db}, dir.path("0"), &out, &err), 0);
  EXPECT_NE(out.find("gone: the next campaign run recovers it"), std::string::npos) << out;
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "-q"}, dir.path("1"), &out, &err), 0) << out << err;
  EXPECT_NE(out.find("4/4 jobs done"), std::string::npos) << out;
  Database d(db, Database::Mode::ReadOnly);
  EXPECT_EQ(rows(d, "SELECT run, outcome FROM job_runs WHERE job_id = '" + stale_id + "' ORDER BY run"),
            (std::vector<std::vector<std::string>>{{"1", "abandoned"}, {"2", "done"}}));
}

TEST(CampaignRun, JobsHeldByAnotherHostStayHeldUntilThatHostIsNamedGone) {
  // A store shared between machines (or carried from one to the next): a campaign process on
  // another host cannot be checked, so its jobs stay held until the user says that host is gone.
  ScratchDir dir("run");
  const nlohmann::json doc = tiny_campaign("lost", 1);
  const std::string c = write_json(dir.path("c.json"), doc);
  const std::string db = dir.path("lost.sqlite");
  std::string held_id;
  {
    const CampaignSpec spec = parse_campaign(doc);
    const std::vector<Job> jobs = expand(spec);
    Store store(db, Store::Access::Write);
    store.register_campaign(spec, jobs);
    held_id = jobs[1].id;
    ASSERT_TRUE(store.claim(held_id, ProcessIdentity{"lost-machine", 4242, "boot:1"}, 3, false));
    // Its run's last progress record (on a file system both hosts see).
    std::filesystem::create_directories(store.job_dir(held_id));
    write_json(store.job_dir(held_id) + "/progress.json",
               {{"phase", "measure"}, {"strain", 3.0}, {"target_strain", 11.0}, {"steps", 100}, {"steps_per_second", 4700.0},
                {"eta_seconds", 2100.0}, {"estimates", {{"mu", {{"mean", 0.373}, {"stderr", 0.002}}}}}});
  }
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "status", c, "--db", db}, dir.path("0"), &out, &err), 0);
  EXPECT_NE(out.find("campaign process 4242 on lost-machine (another host: if that machine is gone, campaign run "
                     "--host-gone lost-machine takes it over)\n"
                     "      strain 3.00/11.00 (measure), 4.7e+03 steps/s, ETA 35m00s, mu 0.373 +- 0.002"),
            std::string::npos)
      << out;
  run_grains({"campaign", "run", c, "--db", db, "-q"}, dir.path("1"), &out, &err);
  EXPECT_NE(out.find("3/4 jobs done"), std::string::npos) << out << err;
  EXPECT_EQ(count(db, "SELECT count(*) FROM jobs WHERE state = 'running' AND owner_host = 'lost-machine'"), 1);
  // This host's processes and SLURM tasks are not for --host-gone.
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--host-gone", host_name()}, dir.path("2"), &out, &err), 2);
  EXPECT_NE(err.find("is this host"), std::string::npos) << err;
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "--host-gone", "slurm:12_3"}, dir.path("3"), &out, &err), 2);
  EXPECT_NE(err.find("grains campaign collect"), std::string::npos) << err;
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "-q", "--host-gone", "other-machine"}, dir.path("4"), &out, &err), 0);
  EXPECT_EQ(count(db, "SELECT count(*) FROM jobs WHERE state = 'running'"), 1) << "only the host named is gone";
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "-q", "--host-gone", "lost-machine"}, dir.path("5"), &out, &err), 0)
      << out << err;
  EXPECT_NE(out.find("4/4 jobs done"), std::string::npos) << out;
  Database d(db, Database::Mode::ReadOnly);
  EXPECT_EQ(rows(d, "SELECT run, outcome, host FROM job_runs WHERE job_id = '" + held_id + "' ORDER BY run"),
            (std::vector<std::vector<std::string>>{{"1", "abandoned", "lost-machine"}, {"2", "done", host_name()}}));
}

TEST(CampaignRun, RetestDriftRestoresTheCalibratedTestFromTheJobsTimeSeries) {
  ScratchDir dir("run");
  const std::string c = write_json(dir.path("c.json"), tiny_campaign("retest", 1, 0.2));
  const std::string db = dir.path("retest.sqlite");
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "run", c, "--db", db, "-q"}, dir.path("0"), &out, &err), 0) << out << err;
  std::vector<Store::StoredSummary> original;
  {
    // Make the stored summaries look like the older rule's: no p-values, another drifting list.
    Store store(db, Store::Access::Write);
    original = store.done_summaries("retest");
    ASSERT_EQ(original.size(), 4u);
    for (const Store::StoredSummary& j : original) {
      nlohmann::json old = j.summary;
      int trends = 0;
      for (auto& [name, q] : old.items())
        if (q.is_object() && q.contains("trend")) {
          q["trend"].erase("p_value");
          q["trend"].erase("blocks");
          q["trend"]["t_statistic"] = 99.0;
          ++trends;
        }
      ASSERT_GT(trends, 10);
      old["drifting"] = {"phi"};
      store.replace_summary(j.id, old);
    }
  }
  ASSERT_EQ(run_grains({"campaign", "retest-drift", db, "--dry-run"}, dir.path("1"), &out, &err), 0) << out << err;
  EXPECT_NE(out.find("4 would be retested"), std::string::npos) << out;
  ASSERT_EQ(run_grains({"campaign", "retest-drift", c, "--db", db}, dir.path("2"), &out, &err), 0) << out << err;
  EXPECT_NE(out.find("4 retested"), std::string::npos) << out;
  {
    Store store(db, Store::Access::Read);
    const std::vector<Store::StoredSummary> now = store.done_summaries();
    ASSERT_EQ(now.size(), original.size());
    for (std::size_t k = 0; k < now.size(); ++k) {
      const nlohmann::json &a = original[k].summary, &b = now[k].summary;
      ASSERT_EQ(now[k].id, original[k].id);
      EXPECT_EQ(b["drifting"], a["drifting"]) << "the run's own list, from its time series";
      EXPECT_EQ(b["drift_retest"]["previous_drifting"], nlohmann::json({"phi"}));
      for (const char* q : {"phi", "sigma_xy", "sigma_yy", "mu", "z", "inertial_number"}) {
        EXPECT_EQ(b[q]["mean"], a[q]["mean"]) << q << ": the stored statistics are kept";
        EXPECT_EQ(b[q]["trend"]["blocks"], a[q]["trend"]["blocks"]) << q;
        EXPECT_NEAR(b[q]["trend"]["p_value"].get<double>(), a[q]["trend"]["p_value"].get<double>(), 1e-6) << q;
        EXPECT_NEAR(b[q]["trend"]["t_statistic"].get<double>(), a[q]["trend"]["t_statistic"].get<double>(), 1e-5) << q;
      }
    }
  }
  ASSERT_EQ(run_grains({"campaign", "retest-drift", db}, dir.path("3"), &out, &err), 0) << out << err;
  EXPECT_NE(out.find("0 retested (0 with another drifting list), 4 already with the calibrated test"), std::string::npos) << out;

  // A summary its time series does not match is refused and named; a job without one is skipped.
  {
    Store store(db, Store::Access::Write);
    nlohmann::json bad = original[0].summary;
    bad["phi"]["trend"].erase("p_value");
    bad["phi"]["mean"] = bad["phi"]["mean"].get<double>() * 1.01;
    store.replace_summary(original[0].id, bad);
    nlohmann::json gone = original[1].summary;
    gone["phi"]["trend"].erase("p_value");
    store.replace_summary(original[1].id, gone);
    std::filesystem::rename(store.job_dir(original[1].id) + "/timeseries.csv", dir.path("moved.csv"));
  }
  ASSERT_EQ(run_grains({"campaign", "retest-drift", db}, dir.path("4"), &out, &err), 2) << out << err;
  EXPECT_NE(out.find("refused: 'phi': the time series gives the mean"), std::string::npos) << out;
  EXPECT_NE(out.find("skipped: no "), std::string::npos) << out;
  EXPECT_NE(out.find("0 retested (0 with another drifting list), 2 already with the calibrated test, 1 without a time "
                     "series here, 1 refused"),
            std::string::npos)
      << out;
}

}  // namespace
}  // namespace grains::campaign
