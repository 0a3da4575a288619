// The SQLite store: registration is idempotent, claims are exclusive, stale holders are told
// apart from live ones, a real run's summary is stored completely, and status stays on
// indexes at 10^5 jobs.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

#include "campaign/campaign_spec.hpp"
#include "campaign/job_identity.hpp"
#include "campaign/status.hpp"
#include "campaign/store.hpp"
#include "campaign_support.hpp"

namespace grains::campaign {
namespace {

using testing::ScratchDir;
using testing::tiny_campaign;

// The identity of a process that has exited (and been reaped).
ProcessIdentity dead_process() {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::pause();
    ::_exit(0);
  }
  ProcessIdentity id = process_identity(pid);
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return id;
}

TEST(CampaignStore, RegisteringIsIdempotentAndExtendingAddsOnlyNewJobs) {
  ScratchDir dir("store");
  Store store(dir.path("c.sqlite"), Store::Access::Write);
  EXPECT_EQ(store.journal_mode(), "wal");
  const CampaignSpec small = parse_campaign(tiny_campaign("c", 2, 0.05, {0.005, 0.01}));
  EXPECT_EQ(store.register_campaign(small, expand(small)).added, 8u);
  EXPECT_EQ(store.register_campaign(small, expand(small)).added, 0u);
  const CampaignSpec big = parse_campaign(tiny_campaign("c", 3, 0.05, {0.005, 0.01, 0.02}));
  const RegisterReport r = store.register_campaign(big, expand(big));
  EXPECT_EQ(r.jobs, 18u);
  EXPECT_EQ(r.added, 10u);
  EXPECT_EQ(store.counts("c").total, 18);
  EXPECT_EQ(store.counts("c").get(job_state::pending), 18);
  EXPECT_EQ(store.unfinished_jobs("c").size(), 18u);
  // A job's stored scene is the one its id hashes.
  for (const Job& j : expand(big)) EXPECT_EQ(job_id(store.job_scene(j.id)), j.id);
  EXPECT_EQ(store.db().scalar_integer("SELECT count(*) FROM state_points"), 6);
}

TEST(CampaignStore, ClaimsAreExclusiveAndOnlyTheHolderFinishes) {
  ScratchDir dir("store");
  Store store(dir.path("c.sqlite"), Store::Access::Write);
  const CampaignSpec spec = parse_campaign(tiny_campaign("c"));
  const std::vector<Job> jobs = expand(spec);
  store.register_campaign(spec, jobs);
  const ProcessIdentity me = this_process();
  ProcessIdentity other = me;
  other.pid = me.pid + 1;
  other.start = "elsewhere";

  const auto mine = store.claim(jobs[0].id, me, 3, false);
  ASSERT_TRUE(mine);
  EXPECT_EQ(mine->run, 1);
  EXPECT_FALSE(store.claim(jobs[0].id, other, 3, false)) << "a held job cannot be claimed again";
  EXPECT_FALSE(store.claim(jobs[0].id, me, 3, false));
  const ClaimedJob stolen{jobs[0].id, 1};
  EXPECT_FALSE(store.finish_failed(stolen, other, 1, "not mine"));
  EXPECT_TRUE(store.finish_failed(*mine, me, 3, "unstable"));
  const auto row = store.job(jobs[0].id);
  EXPECT_EQ(row->state, job_state::failed);
  EXPECT_EQ(row->attempts, 1);
  EXPECT_EQ(row->error.value_or(""), "unstable");
  // Failed jobs are claimed again while attempts < max_attempts.
  EXPECT_FALSE(store.claim(jobs[0].id, me, 1, false));
  const auto again = store.claim(jobs[0].id, me, 2, false);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->run, 2);
  EXPECT_TRUE(store.finish_interrupted(*again, me, 130));
  EXPECT_EQ(store.job(jobs[0].id)->state, job_state::pending);
  EXPECT_EQ(store.job(jobs[0].id)->attempts, 1) << "an interruption is not an attempt";
  EXPECT_EQ(testing::rows(store.db(), "SELECT run, outcome, exit_code FROM job_runs ORDER BY run"),
            (std::vector<std::vector<std::string>>{{"1", "failed", "3"}, {"2", "interrupted", "130"}}));
}

TEST(CampaignStore, LivenessTellsExitedAndReusedPidsFromLiveOnes) {
  EXPECT_EQ(liveness(this_process()), Liveness::Alive);
  EXPECT_EQ(liveness(dead_process()), Liveness::Gone);
  ProcessIdentity reused = this_process();
  reused.start += "0";  // the same pid, started at another time
  EXPECT_EQ(liveness(reused), Liveness::Gone);
  ProcessIdentity remote = this_process();
  remote.host = "another-host.invalid";
  EXPECT_EQ(liveness(remote), Liveness::Unknown);
}

TEST(CampaignStore, TakingOverNeedsTheHolderItNames) {
  ScratchDir dir("store");
  Store store(dir.path("c.sqlite"), Store::Access::Write);
  const CampaignSpec spec = parse_campaign(tiny_campaign("c"));
  const std::vector<Job> jobs = expand(spec);
  store.register_campaign(spec, jobs);
  const ProcessIdentity dead = dead_process();
  ASSERT_TRUE(store.claim(jobs[1].id, dead, 3, false));
  const std::vector<HeldJob> held = store.held_jobs();
  ASSERT_EQ(held.size(), 1u);
  EXPECT_EQ(held[0].owner.pid, dead.pid);
  EXPECT_EQ(liveness(held[0].owner), Liveness::Gone);
  const ProcessIdentity me = this_process();
  HeldJob wrong = held[0];
  wrong.owner.start = "someone else";
  EXPECT_FALSE(store.take_over(wrong, me));
  const auto job = store.take_over(held[0], me);
  ASSERT_TRUE(job);
  EXPECT_FALSE(store.take_over(held[0], me)) << "only one process takes a stale job over";
  store.release(*job, me, "abandoned");
  EXPECT_EQ(store.job(jobs[1].id)->state, job_state::pending);
  EXPECT_EQ(store.db().scalar_text("SELECT outcome FROM job_runs WHERE job_id = '" + jobs[1].id + "'").value_or(""),
            "abandoned");
}

TEST(CampaignStore, StoresEveryQuantityOfARealRunAndTheInertialNumberWhenMissing) {
  ScratchDir dir("store");
  Store store(dir.path("c.sqlite"), Store::Access::Write);
  const CampaignSpec spec = parse_campaign(tiny_campaign("c"));
  const std::vector<Job> jobs = expand(spec);
  store.register_campaign(spec, jobs);
  const std::string out = dir.path("run");
  testing::write_json(dir.path("scene.json"), runnable_scene(jobs[0].scene, 1));
  ASSERT_EQ(testing::run_grains({"run", dir.path("scene.json"), "--out", out, "--quiet"}, dir.path("run")), 0);
  nlohmann::json summary = *read_summary(out);
  const Timeseries ts = read_timeseries(out + "/" + job_files::timeseries);
  ASSERT_FALSE(ts.rows.empty());

  const ProcessIdentity me = this_process();
  const auto a = store.claim(jobs[0].id, me, 3, false);
  ASSERT_TRUE(store.finish_done(*a, me, summary, ts, "measured"));
  std::size_t quantities = 0;
  for (const auto& [k, v] : summary.items())
    if (v.is_object() && v.contains("mean")) ++quantities;
  EXPECT_GE(quantities, 18u);
  Database& db = store.db();
  const std::string where = " WHERE job_id = '" + jobs[0].id + "'";
  EXPECT_EQ(db.scalar_integer("SELECT count(*) FROM results" + where), static_cast<std::int64_t>(quantities));
  EXPECT_EQ(db.scalar_integer("SELECT count(*) FROM timeseries" + where + " AND measured = 1"),
            summary["samples"].get<std::int64_t>());
  EXPECT_EQ(db.scalar_integer("SELECT count(*) FROM timeseries" + where + " AND measured = 0"), 0);
  EXPECT_EQ(db.scalar_text("SELECT outcome FROM job_summaries" + where).value_or(""), summary["outcome"].get<std::string>());
  Statement mu = db.prepare("SELECT mean, stderr, effective_samples FROM results WHERE job_id = ? AND quantity = 'mu'");
  mu.bind(1, jobs[0].id);
  ASSERT_TRUE(mu.step());
  EXPECT_EQ(mu.real(0), summary["mu"]["mean"].get<double>());
  EXPECT_EQ(mu.real(1), summary["mu"]["stderr"].get<double>());
  EXPECT_EQ(store.job(jobs[0].id)->state, job_state::done);

  // A summary without the inertial number (older engines): derived from shear_rate / sqrt(sigma_yy).
  summary.erase("inertial_number");
  const auto b = store.claim(jobs[1].id, me, 3, false);
  ASSERT_TRUE(store.finish_done(*b, me, summary, ts, "none"));
  Statement in = db.prepare("SELECT mean, derived FROM results WHERE job_id = ? AND quantity = 'inertial_number'");
  in.bind(1, jobs[1].id);
  ASSERT_TRUE(in.step());
  const double expected = summary["shear_rate"]["mean"].get<double>() / std::sqrt(summary["sigma_yy"]["mean"].get<double>());
  EXPECT_DOUBLE_EQ(in.real(0), expected);
  EXPECT_EQ(in.integer(1), 1);
  EXPECT_EQ(db.scalar_integer("SELECT count(*) FROM timeseries WHERE job_id = '" + jobs[1].id + "'"), 0);
  EXPECT_EQ(db.scalar_text("PRAGMA integrity_check").value_or(""), "ok");
}

TEST(CampaignStore, StatusStaysOnIndexesAndIsFastAtAHundredThousandJobs) {
  ScratchDir dir("store");
  Store store(dir.path("big.sqlite"), Store::Access::Write);
  // 10^5 jobs: 5000 state points x 20 seeds, built without expansion (no engine needed).
  CampaignSpec spec = parse_campaign(tiny_campaign("big"));
  std::vector<Job> jobs;
  const nlohmann::json base = expand(spec).front().scene;
  for (int p = 0; p < 5000; ++p)
    for (int s = 1; s <= 20; ++s) {
      Job j;
      j.scene = base;
      j.scene["protocol"]["shear_rate"] = 1e-4 * (1 + p);
      j.scene["particles"]["seed"] = s;
      j.id = job_id(j.scene);
      j.state_point_id = state_point_id(j.scene);
      j.seed = static_cast<std::uint64_t>(s);
      j.position = (s - 1) * 5000 + p;
      j.parameters = {{"protocol.shear_rate", j.scene["protocol"]["shear_rate"]}};
      jobs.push_back(std::move(j));
    }
  const auto r0 = std::chrono::steady_clock::now();
  store.register_campaign(spec, jobs);
  std::cout << "[ registering 10^5 jobs: " << std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count() << " s ]\n";
  store.db().exec("UPDATE jobs SET state = 'done' WHERE rowid % 3 = 0");
  store.db().exec("UPDATE jobs SET state = 'failed', attempts = 3, error = 'exit code 3', ended_at = rowid WHERE rowid % 1000 = 1");
  store.db().exec("PRAGMA wal_checkpoint(TRUNCATE)");

  // The plans use indexes, never a scan of the jobs table.
  for (const std::string& sql :
       {std::string("SELECT state, count(*) FROM jobs GROUP BY state"),
        std::string("SELECT j.state, count(*) FROM campaign_jobs c JOIN jobs j INDEXED BY jobs_state_by_id ON j.job_id = c.job_id WHERE c.campaign = 'big' GROUP BY j.state"),
        std::string("SELECT job_id FROM jobs WHERE state = 'running'"),
        std::string("SELECT job_id FROM jobs j WHERE j.state = 'failed' ORDER BY j.ended_at DESC LIMIT 20")}) {
    Statement st = store.db().prepare("EXPLAIN QUERY PLAN " + sql);
    while (st.step()) {
      const std::string step = st.text(3);  // "SCAN jobs USING COVERING INDEX ...", "SEARCH j USING INDEX ..."
      if (step.rfind("SCAN", 0) == 0) {
        EXPECT_NE(step.find("USING COVERING INDEX"), std::string::npos) << sql << ": " << step;
      }
      if (step.rfind("SEARCH", 0) == 0) {
        EXPECT_NE(step.find("INDEX"), std::string::npos) << sql << ": " << step;
      }
    }
  }

  Store reader(dir.path("big.sqlite"), Store::Access::Read);
  const auto t0 = std::chrono::steady_clock::now();
  const StateCounts c = reader.counts("big");
  const std::string report = status_report(reader, std::nullopt);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(c.total, 100000);
  EXPECT_EQ(c.get(job_state::failed), 100);
  EXPECT_EQ(c.get(job_state::done) + c.get(job_state::failed) + c.get(job_state::pending), 100000);
  EXPECT_NE(report.find("100000 jobs"), std::string::npos) << report;
  EXPECT_NE(report.find("failed (big): 100 jobs, the 20 most recent"), std::string::npos) << report;
  std::cout << "[ status at 10^5 jobs: " << seconds << " s ]\n";
  EXPECT_LT(seconds, 5.0) << "generous bound: status takes tens of milliseconds here";
}

}  // namespace
}  // namespace grains::campaign
