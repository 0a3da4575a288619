// Faults: a campaign interrupted by SIGINT twice, or killed with kill -9 at random moments,
// then resumed, ends with the same results as one run straight through, every job done
// exactly once and the database intact after every trial; two campaign processes on one
// database never run the same job twice.
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "campaign_support.hpp"

namespace grains::campaign {
namespace {

using testing::GrainsProcess;
using testing::integrity;
using testing::results_dump;
using testing::rows;
using testing::run_grains;
using testing::ScratchDir;
using testing::write_json;

// 12 jobs of a few tenths of a second each (10^4 steps at shear rate 1e-3 for 1 unit of strain).
nlohmann::json fault_campaign() { return testing::tiny_campaign("faults", 3, 1.0, {0.001, 0.002}); }

std::int64_t count(const std::string& db_path, const std::string& sql) {
  Database db(db_path, Database::Mode::ReadOnly);
  return db.scalar_integer(sql);
}

// The same while a campaign process may still be creating the database: -1 until it can.
std::int64_t count_now(const std::string& db_path, const std::string& sql) {
  if (!std::filesystem::exists(db_path)) return -1;
  try {
    return count(db_path, sql);
  } catch (const std::exception&) {
    return -1;
  }
}

// Whether a job running in the store at db_path has written samples (5 or more lines of its
// timeseries.csv under jobs_dir), so that a stop now leaves it a checkpoint.
bool a_running_job_has_samples(const std::string& db_path, const std::string& jobs_dir) {
  try {
    if (count_now(db_path, "SELECT count(*) FROM job_runs") < 1) return false;
    Database d(db_path, Database::Mode::ReadOnly);
    for (const auto& r : rows(d, "SELECT job_id FROM job_runs WHERE outcome = 'running' AND child_pid IS NOT NULL")) {
      const std::string text = testing::read_text(jobs_dir + "/" + r[0] + "/timeseries.csv");
      if (std::count(text.begin(), text.end(), '\n') >= 5) return true;
    }
  } catch (const std::exception&) {
  }
  return false;
}

// The working directory of one trial's process, "t<trial>" (appended, not "t" + string: GCC 12
// warns falsely, -Wrestrict, on that operator+).
std::string trial_dir(int trial) {
  std::string name = "t";
  name += std::to_string(trial);
  return name;
}

// Every job done, each by exactly one run that ended "done", and no run left open.
void expect_each_job_done_once(const std::string& db_path, std::int64_t jobs) {
  EXPECT_EQ(count(db_path, "SELECT count(*) FROM jobs WHERE state = 'done'"), jobs);
  EXPECT_EQ(count(db_path, "SELECT count(*) FROM job_runs WHERE outcome = 'done'"), jobs);
  EXPECT_EQ(count(db_path, "SELECT count(DISTINCT job_id) FROM job_runs WHERE outcome = 'done'"), jobs);
  EXPECT_EQ(count(db_path, "SELECT count(*) FROM job_runs WHERE outcome = 'running'"), 0);
  EXPECT_EQ(count(db_path, "SELECT count(*) FROM job_summaries"), jobs);
  EXPECT_EQ(count(db_path, "SELECT count(*) FROM (SELECT job_id FROM results GROUP BY job_id HAVING count(*) != "
                           "(SELECT count(*) FROM results WHERE job_id = (SELECT min(job_id) FROM results)))"),
            0);
}

class CampaignFaults : public ::testing::Test {
 protected:
  // The same campaign run straight through, once for all the tests here.
  static void SetUpTestSuite() {
    dir_ = new ScratchDir("faults");
    campaign_ = write_json(dir_->path("c.json"), fault_campaign());
    reference_ = dir_->path("reference.sqlite");
    std::string out, err;
    ASSERT_EQ(run_grains({"campaign", "run", campaign_, "--db", reference_, "-q"}, dir_->path("ref"), &out, &err), 0) << out << err;
    ASSERT_EQ(count(reference_, "SELECT count(*) FROM jobs WHERE state = 'done'"), 12);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static void expect_same_results(const std::string& db_path) {
    const auto a = results_dump(reference_), b = results_dump(db_path);
    for (const auto& [table, ref_rows] : a) {
      ASSERT_EQ(b.at(table).size(), ref_rows.size()) << table;
      for (std::size_t k = 0; k < ref_rows.size(); ++k) ASSERT_EQ(b.at(table)[k], ref_rows[k]) << table << " row " << k;
    }
  }
  static ScratchDir* dir_;
  static std::string campaign_, reference_;
};
ScratchDir* CampaignFaults::dir_ = nullptr;
std::string CampaignFaults::campaign_, CampaignFaults::reference_;

TEST_F(CampaignFaults, InterruptedTwiceBySigintAndResumedEqualsAStraightRun) {
  ScratchDir dir("sigint");
  const std::string db = dir.path("sigint.sqlite");
  for (int trial = 0; trial < 2; ++trial) {
    const std::int64_t runs_before = std::filesystem::exists(db) ? count(db, "SELECT count(*) FROM job_runs") : 0;
    GrainsProcess p({"campaign", "run", campaign_, "--db", db, "-q"}, dir.path(trial_dir(trial)));
    // Interrupt while one of this process's jobs is past its preparation (it has written
    // samples), so that it stops with a checkpoint.
    ASSERT_TRUE(testing::eventually([&] {
      if (count_now(db, "SELECT count(*) FROM job_runs") <= runs_before) return false;
      try {
        Database d(db, Database::Mode::ReadOnly);
        for (const auto& r : rows(d, "SELECT job_id FROM job_runs WHERE outcome = 'running' AND child_pid IS NOT NULL")) {
          const std::string ts = dir.path("sigint.jobs/" + r[0] + "/timeseries.csv");
          const std::string text = testing::read_text(ts);
          if (std::count(text.begin(), text.end(), '\n') >= 5) return true;
        }
      } catch (const std::exception&) {
      }
      return false;
    }));
    p.signal(SIGINT);
    ASSERT_EQ(p.wait(), 130) << p.out() << p.err();
    EXPECT_NE(p.out().find("run the same command again to continue"), std::string::npos) << p.out();
    EXPECT_EQ(integrity(db), "ok");
    EXPECT_EQ(count(db, "SELECT count(*) FROM jobs WHERE state = 'running'"), 0) << "the stop leaves no job held";
    EXPECT_GE(count(db, "SELECT count(*) FROM job_runs WHERE outcome = 'interrupted'"), trial + 1);
  }
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "run", campaign_, "--db", db, "-q"}, dir.path("final"), &out, &err), 0) << out << err;
  EXPECT_EQ(integrity(db), "ok");
  expect_each_job_done_once(db, 12);
  // Interrupted runs continued from their checkpoints.
  EXPECT_GE(count(db, "SELECT count(*) FROM job_runs WHERE resumed = 1 AND outcome = 'done'"), 1);
  EXPECT_GE(count(db, "SELECT count(*) FROM job_summaries WHERE resumes >= 1"), 1);
  expect_same_results(db);
}

TEST_F(CampaignFaults, ARefusedCheckpointStartsItsJobAgainAndKeepsWhy) {
  // A checkpoint damaged between two campaign processes is refused by its run (exit code 4):
  // the job starts again from its scene and ends as if never stopped, and the run's own words
  // on why stay in job_runs.error, since the restart overwrites stderr.log.
  ScratchDir dir("refused");
  const std::string db = dir.path("refused.sqlite");
  GrainsProcess p({"campaign", "run", campaign_, "--db", db, "-q"}, dir.path("t"));
  std::vector<std::string> checkpoints;
  ASSERT_TRUE(testing::eventually([&] { return a_running_job_has_samples(db, dir.path("refused.jobs")); }));
  p.signal(SIGINT);
  ASSERT_EQ(p.wait(), 130) << p.out() << p.err();
  for (const auto& e : std::filesystem::directory_iterator(dir.path("refused.jobs")))
    if (std::filesystem::exists(e.path() / "checkpoint.bin")) checkpoints.push_back((e.path() / "checkpoint.bin").string());
  ASSERT_GE(checkpoints.size(), 1u) << "the stop left no checkpoint to damage";
  for (const std::string& c : checkpoints) {  // one byte flipped past the header: the checksum catches it
    std::fstream f(c, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(0, std::ios::end);
    const std::streamoff middle = f.tellg() / 2;
    f.seekg(middle);
    char byte = 0;
    f.read(&byte, 1);
    byte = static_cast<char>(byte ^ 0x5a);
    f.seekp(middle);
    f.write(&byte, 1);
  }
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "run", campaign_, "--db", db}, dir.path("final"), &out, &err), 0) << out << err;
  EXPECT_EQ(integrity(db), "ok");
  expect_each_job_done_once(db, 12);
  expect_same_results(db);
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs WHERE outcome = 'checkpoint_refused'"),
            static_cast<std::int64_t>(checkpoints.size()));
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs WHERE outcome = 'checkpoint_refused' AND exit_code = 4 AND "
                      "error LIKE '%checksum mismatch%'"),
            static_cast<std::int64_t>(checkpoints.size()))
      << "the refusal's reason is kept with its run";
  EXPECT_EQ(count(db, "SELECT count(*) FROM jobs WHERE attempts != 1"), 0) << "a refused checkpoint costs no attempt";
  EXPECT_NE((out + err).find("checkpoint refused (exit code 4: "), std::string::npos) << out << err;
  EXPECT_NE((out + err).find("checksum mismatch"), std::string::npos) << out << err;
}

TEST_F(CampaignFaults, AStopDeliveredTwiceAtOnceStillLetsTheRunsCheckpoint) {
  // `timeout --signal=INT` sends its signal to the process and again to its process group: one
  // stop, twice within microseconds. The runs must still checkpoint (interrupted, not killed).
  ScratchDir dir("double");
  const std::string db = dir.path("double.sqlite");
  GrainsProcess p({"campaign", "run", campaign_, "--db", db, "-q"}, dir.path("t"));
  ASSERT_TRUE(testing::eventually([&] { return a_running_job_has_samples(db, dir.path("double.jobs")); }));
  p.signal(SIGINT);
  p.signal(SIGINT);
  ASSERT_EQ(p.wait(), 130) << p.out() << p.err();
  EXPECT_EQ(p.err().find("killing the running jobs"), std::string::npos) << p.err();
  EXPECT_EQ(count(db, "SELECT count(*) FROM jobs WHERE state = 'failed'"), 0);
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs WHERE outcome = 'failed'"), 0);
  EXPECT_GE(count(db, "SELECT count(*) FROM job_runs WHERE outcome = 'interrupted'"), 1);
  EXPECT_EQ(integrity(db), "ok");
}

TEST_F(CampaignFaults, KilledAtRandomMomentsAndResumedEqualsAStraightRun) {
  ScratchDir dir("kill9");
  const std::string db = dir.path("kill9.sqlite");
  const char* env = std::getenv("GRAINS_FAULT_SEED");
  const unsigned seed = env ? static_cast<unsigned>(std::stoul(env)) : std::random_device{}();
  std::cout << "[ kill -9 moments from seed " << seed << " (GRAINS_FAULT_SEED) ]\n";
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> moment(0.02, 0.8);
  for (int trial = 0; trial < 5; ++trial) {
    GrainsProcess p({"campaign", "run", campaign_, "--db", db, "-q"}, dir.path(trial_dir(trial)));
    std::this_thread::sleep_for(std::chrono::duration<double>(moment(rng)));
    p.signal(SIGKILL);
    const int rc = p.wait();
    EXPECT_TRUE(rc == 137 || rc == 0) << rc << p.err();
    if (std::filesystem::exists(db)) {
      EXPECT_EQ(integrity(db), "ok") << "after kill -9 number " << trial;
    }
  }
  std::string out, err;
  ASSERT_EQ(run_grains({"campaign", "run", campaign_, "--db", db, "-q"}, dir.path("final"), &out, &err), 0) << out << err;
  EXPECT_EQ(integrity(db), "ok");
  expect_each_job_done_once(db, 12);
  expect_same_results(db);
  Database d(db, Database::Mode::ReadOnly);
  for (const auto& r : rows(d, "SELECT outcome, resumed, count(*) FROM job_runs GROUP BY outcome, resumed"))
    std::cout << "[ runs " << r[0] << (r[1] == "1" ? " (resumed from a checkpoint)" : "") << ": " << r[2] << " ]\n";
}

TEST_F(CampaignFaults, TwoCampaignProcessesOnOneDatabaseNeverRunTheSameJob) {
  ScratchDir dir("two");
  const std::string db = dir.path("two.sqlite");
  // b starts once a holds its first job. a runs one job at a time and its 12 take seconds, b's
  // start-up a tenth of that, so b has jobs left to take: "both ran jobs" does not rest on
  // which process the operating system happens to start first.
  GrainsProcess a({"campaign", "run", campaign_, "--db", db, "--jobs", "1", "-q"}, dir.path("a"));
  const auto t0 = std::chrono::steady_clock::now();
  while (count_now(db, "SELECT count(*) FROM job_runs") < 1) {
    ASSERT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(60)) << "a never claimed a job";
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_LT(count_now(db, "SELECT count(*) FROM jobs WHERE state = 'done'"), 6) << "a ran too far before b started";
  GrainsProcess b({"campaign", "run", campaign_, "--db", db, "--jobs", "1", "-q"}, dir.path("b"));
  ASSERT_EQ(a.wait(), 0) << a.err();
  ASSERT_EQ(b.wait(), 0) << b.err();
  EXPECT_EQ(integrity(db), "ok");
  // Each job started exactly once, by one of the two.
  EXPECT_EQ(count(db, "SELECT count(*) FROM job_runs"), 12);
  expect_each_job_done_once(db, 12);
  Database d(db, Database::Mode::ReadOnly);
  const auto runners = rows(d, "SELECT runner_pid, count(*) FROM job_runs GROUP BY runner_pid");
  EXPECT_EQ(runners.size(), 2u) << "both processes ran jobs";
  expect_same_results(db);
}

}  // namespace
}  // namespace grains::campaign
