// Checkpoint and restart: N steps + checkpoint + N steps equals 2N steps bit for bit; an
// interrupted run resumed gives the summary of one never stopped; bad checkpoints refused; a
// run's timeseries.csv read back gives its summary's statistics.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "io/checkpoint.hpp"
#include "run/runner.hpp"
#include "run/summary.hpp"
#include "scene/scene.hpp"
#include "scene/schema_validator.hpp"
#include "support/systems.hpp"
#include "version.hpp"

using namespace grains;
using namespace grains::testing;

namespace {
bool same_bits(const Simulation& a, const Simulation& b) {
  const ParticleState &p = a.particles(), &q = b.particles();
  if (p.size() != q.size()) return false;
  if (std::memcmp(p.body.data(), q.body.data(), p.size() * sizeof(Body)) != 0) return false;
  if (std::memcmp(p.force.data(), q.force.data(), p.size() * sizeof(Vec3)) != 0) return false;
  if (std::memcmp(p.torque.data(), q.torque.data(), p.size() * sizeof(Vec3)) != 0) return false;
  if (a.box().ly != b.box().ly || a.box().offset != b.box().offset || a.box().shear_rate != b.box().shear_rate) return false;
  return a.step_count() == b.step_count() && a.strain() == b.strain();
}

void check_restart_is_bit_exact(const Scene& s, int n) {
  Simulation straight(s), first(s);
  straight.prepare();
  first.prepare();
  for (int k = 0; k < 2 * n; ++k) straight.step(k % 97 == 0);
  for (int k = 0; k < n; ++k) first.step(k % 97 == 0);
  BinaryWriter w;
  first.save_state(w);
  Simulation second(s);
  BinaryReader r(w.bytes().data(), w.bytes().size());
  second.load_state(r);
  EXPECT_TRUE(r.at_end());
  for (int k = n; k < 2 * n; ++k) second.step(k % 97 == 0);
  EXPECT_TRUE(same_bits(straight, second)) << s.protocol.name();
}

// A 200-particle fixed-Sigma_yy run of 0.4 strain (0.1 transient); `tag` identifies the scene in
// the checkpoint header.
Scene short_run_scene(const char* tag) {
  Scene s = normal_stress_scene(200, 1e-3, 1e-2, 0.57);
  s.run.transient_strain = 0.1;
  s.run.measure_strain = 0.3;
  s.json = {{"test", tag}};
  return s;
}

nlohmann::json results_only(nlohmann::json s) {
  for (const char* k : {"wall_seconds", "cpu_seconds", "prepare_wall_seconds", "steps_per_second", "resumes",
                        "error_vs_cost", "threads"})
    s.erase(k);
  return s;
}
}  // namespace

TEST(Checkpoint, RestartIsBitForBitForEveryProtocol) {
  check_restart_is_bit_exact(packed_scene(300, 0.6, 1e-2), 1500);
  Scene fns = normal_stress_scene(300, 1e-3, 1e-2, 0.58);
  check_restart_is_bit_exact(fns, 1500);
  check_restart_is_bit_exact(shear_stress_scene(300, 0.58, 2e-4, 1e-2, 0.05), 1500);
}

TEST(Checkpoint, RestartIsBitForBitForAWetScene) {
  // The implicit lubrication's warm start remembers the previous solve: it is checkpointed too.
  Scene s = packed_scene(300, 0.58, 1e-2);
  Scene::Lubrication l;
  l.viscosity = 1.0;
  s.lubrication = l;
  check_restart_is_bit_exact(s, 1000);
  // With the log-order terms (a second solve, for velocities and spins).
  s.lubrication->log_terms = true;
  check_restart_is_bit_exact(s, 600);
}

TEST(Checkpoint, InterruptedRunResumesToTheSameSummary) {
  const std::string dir = ::testing::TempDir() + "/grains_ckpt_runner";
  std::filesystem::remove_all(dir);
  const Scene s = short_run_scene("interrupted");
  const nlohmann::json straight = Runner(s, RunOptions{"", 1, false, 0, ""}).run();
  // Interrupted at 40% of the run (inside the start-up or the transient), then 30% later.
  const long steps = straight["steps"].get<long>();
  ASSERT_GT(steps, 3000);
  {
    Runner r(s, RunOptions{dir, 1, false, 0, ""});
    r.stop_after_steps(steps * 4 / 10 + 1);
    EXPECT_THROW(r.run(), Interrupted);
  }
  ASSERT_TRUE(std::filesystem::exists(Runner::checkpoint_path(dir)));
  {  // a second interruption, from the resumed run
    Runner r(s, RunOptions{dir, 1, false, 0, ""});
    r.stop_after_steps(steps * 3 / 10);
    EXPECT_THROW(r.resume(), Interrupted);
  }
  Runner r(s, RunOptions{dir, 1, false, 0, ""});
  const nlohmann::json resumed = r.resume();
  EXPECT_EQ(resumed["resumes"], 2);
  nlohmann::json a = results_only(straight), b = results_only(resumed);
  EXPECT_EQ(a.dump(), b.dump());
  // The time series was cut back to the checkpoint and continued: one row per sample.
  std::ifstream ts(dir + "/timeseries.csv");
  const long lines = std::count(std::istreambuf_iterator<char>(ts), {}, '\n');
  EXPECT_EQ(lines, 1 + static_cast<long>(std::llround(straight["strain"].get<double>() / s.run.sample_every_strain)));
  EXPECT_FALSE(std::filesystem::exists(Runner::checkpoint_path(dir)));  // removed when done
}

TEST(Checkpoint, TheTimeSeriesReadBackGivesTheSummarysStatisticsDryAndWet) {
  // read_measured_samples inverts the runner's timeseries.csv writer: the steady state computed
  // from the file equals the run's own to the file's 10 digits, for every quantity (the wet
  // scene's contact and lubrication parts included), and retest_drift accepts it unchanged.
  for (const bool wet : {false, true}) {
    const std::string dir = ::testing::TempDir() + "/grains_readback_" + (wet ? "wet" : "dry");
    std::filesystem::remove_all(dir);
    Scene s = packed_scene(200, 0.56, 0.01, 5);
    if (wet) {
      Scene::Lubrication l;
      l.viscosity = 0.5;
      s.lubrication = l;
    }
    s.run.transient_strain = 0.05;
    s.run.measure_strain = 0.3;
    s.run.sample_every_strain = 0.005;
    const nlohmann::json run = Runner(s, RunOptions{dir, 1, false, 0, ""}).run();
    ASSERT_EQ(run["outcome"], "completed");
    const std::vector<Sample> samples = read_measured_samples(dir + "/timeseries.csv");
    ASSERT_EQ(samples.size(), run["samples"].get<std::size_t>());
    const nlohmann::json again = steady_state_json(samples, s.run.sample_every_strain, wet ? 0.5 : 0.0);
    int compared = 0;
    for (const auto& [name, q] : run.items()) {
      if (!q.is_object() || !q.contains("mean") || !q.contains("stderr") || !q["mean"].is_number()) continue;
      ASSERT_TRUE(again.contains(name)) << name;
      const double a = q["mean"].get<double>(), se = std::fabs(q["stderr"].get<double>());
      // retest_drift's tolerance: the file's digits, and the wet contact part is pair - lubrication.
      EXPECT_NEAR(again[name]["mean"].get<double>(), a, 1e-6 * (std::fabs(a) + se)) << name << (wet ? " (wet)" : "");
      if (q.contains("trend")) {
        EXPECT_EQ(again[name]["trend"]["blocks"], q["trend"]["blocks"]) << name;
      }
      ++compared;
    }
    EXPECT_GE(compared, wet ? 25 : 20);
    if (wet) {
      EXPECT_TRUE(again.contains("lubrication_sigma_xy") && again.contains("contact_sigma_yy"));
    }
    // A scene built in code has no JSON document; a run from a scene file records this.
    nlohmann::json stored = run;
    stored["scene"]["run"]["sample_every_strain"] = s.run.sample_every_strain;
    const DriftRetest r = retest_drift(stored, samples);
    EXPECT_EQ(r.after, r.before) << (wet ? "wet" : "dry");
    // A cut file is not the run's.
    const std::vector<Sample> cut(samples.begin(), samples.end() - 1);
    EXPECT_THROW(retest_drift(stored, cut), InputError);
    std::filesystem::remove_all(dir);
  }
}

TEST(Checkpoint, TheProgressFileCarriesTheRunningEstimatesWithTheirErrors) {
  // What `grains campaign status` shows beside a running job: strain, rate, ETA and the running
  // error bars of the quantities a target-error stop would watch (here the protocol's: mu, phi).
  const std::string dir = ::testing::TempDir() + "/grains_progress_file";
  std::filesystem::remove_all(dir);
  const Scene s = short_run_scene("progress");
  const nlohmann::json summary = Runner(s, RunOptions{dir, 1, false, 0, dir + "/progress.json"}).run();
  std::ifstream in(dir + "/progress.json");
  const nlohmann::json p = nlohmann::json::parse(in);
  EXPECT_EQ(p["phase"], "completed");
  EXPECT_EQ(p["eta_seconds"], 0.0);
  ASSERT_TRUE(p.contains("estimates")) << p.dump();
  for (const std::string& q : s.protocol.default_target_quantities()) {
    ASSERT_TRUE(p["estimates"].contains(q)) << q << ": " << p.dump();
    // The final record is the summary's estimate of the whole measured window.
    EXPECT_DOUBLE_EQ(p["estimates"][q]["mean"].get<double>(), summary[q]["mean"].get<double>()) << q;
    EXPECT_DOUBLE_EQ(p["estimates"][q]["stderr"].get<double>(), summary[q]["stderr"].get<double>()) << q;
  }
}

TEST(Checkpoint, AResumeWithoutTheTimeSeriesItIndexesIsRefusedNamingTheFile) {
  // A job directory copied with its checkpoint but not its time series (the rows before the
  // checkpoint are only in the file): the resume says which file and what to do, and leaves the
  // checkpoint for a complete copy (a campaign run then removes it and starts the job again).
  const std::string dir = ::testing::TempDir() + "/grains_ckpt_no_series";
  std::filesystem::remove_all(dir);
  const Scene s = short_run_scene("no series");
  {
    Runner r(s, RunOptions{dir, 1, false, 0, ""});
    r.stop_after_steps(2000);
    EXPECT_THROW(r.run(), Interrupted);
  }
  const std::string series = dir + "/timeseries.csv";
  const auto bytes = std::filesystem::file_size(series);
  auto refused = [&](const std::string& words) {
    try {
      Runner(s, RunOptions{dir, 1, false, 0, ""}).resume();
      ADD_FAILURE() << "resumed";
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(series), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
    EXPECT_TRUE(std::filesystem::exists(Runner::checkpoint_path(dir)));
  };
  const std::string header = [&] {
    std::ifstream in(series);
    std::string line;
    std::getline(in, line);
    return line;
  }();
  ASSERT_GT(bytes, header.size() + 1) << "the checkpoint indexes rows after the header";
  std::filesystem::remove(series);
  refused("complete copy of the job directory");
  std::ofstream(series) << header << "\n";  // shorter than the checkpoint recorded
  refused("has " + std::to_string(header.size() + 1) + " bytes, the checkpoint recorded " + std::to_string(bytes));
}

TEST(Checkpoint, OtherVersionOtherSceneTruncatedOrCorruptedIsRefused) {
  const std::string path = ::testing::TempDir() + "/grains_refuse.bin";
  write_checkpoint(path, {"v1", "{\"a\":1}"}, std::string(1000, 'x'));
  EXPECT_EQ(read_checkpoint(path, {"v1", "{\"a\":1}"}), std::string(1000, 'x'));
  auto refused = [&](const CheckpointHeader& h, const std::string& words) {
    try {
      read_checkpoint(path, h);
      ADD_FAILURE() << "accepted";
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  refused({"v2", "{\"a\":1}"}, "written by grains v1");
  refused({"v1", "{\"a\":2}"}, "different scene");
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
  refused({"v1", "{\"a\":1}"}, "corrupted or truncated");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;
  std::ofstream(path, std::ios::binary | std::ios::trunc) << flipped;
  refused({"v1", "{\"a\":1}"}, "checksum");
  std::ofstream(path, std::ios::binary | std::ios::trunc) << "not a checkpoint at all";
  refused({"v1", "{\"a\":1}"}, "not a grains checkpoint");
}

namespace {
std::string small_scene_file(const std::string& dir) {
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/scene.in.json";
  std::ofstream(path) << R"({
    "particles": {"count": 200, "radii": [1.0, 1.4], "number_fractions": [0.5, 0.5], "seed": 11,
                  "preparation": {"grow_steps": 2000, "relax_steps": 500}},
    "contact": {"stiffness": 1.0, "friction": 0.5, "restitution": 0.5},
    "protocol": {"type": "fixed_volume", "phi": 0.6, "shear_rate": 0.005},
    "run": {"dt": 0.01, "transient_strain": 0.2, "measure_strain": 3.0, "sample_every_strain": 0.01,
            "progress_every_seconds": 0}})";
  return path;
}

// Runs grains; with stop_file, sends SIGTERM once that progress file reports the measured
// window under way (so the test does not depend on the machine's speed).
int run_exe(const std::vector<std::string>& args, const std::string& stop_file = "") {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(GRAINS_EXE));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (!freopen("/dev/null", "w", stdout) || !freopen("/dev/null", "w", stderr)) _exit(126);
    execv(GRAINS_EXE, argv.data());
    _exit(127);
  }
  int status = 0;
  if (!stop_file.empty()) {
    while (waitpid(pid, &status, WNOHANG) == 0) {
      std::ifstream in(stop_file);
      std::string text((std::istreambuf_iterator<char>(in)), {});
      if (text.find("\"measure\"") != std::string::npos && text.find("\"strain\":0.") == std::string::npos) {
        kill(pid, SIGTERM);  // past strain 1.0, inside the measured window
        break;
      }
      usleep(2000);
    }
  }
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}
}  // namespace

TEST(Checkpoint, SigtermThenResumeGivesTheSameSummaryAsAnUninterruptedRun) {
  const std::string base = ::testing::TempDir() + "/grains_sigterm";
  std::filesystem::remove_all(base);
  const std::string scene = small_scene_file(base);
  ASSERT_EQ(run_exe({"run", scene, "--out", base + "/straight", "-q", "--threads", "1"}), 0);
  const std::string progress = base + "/progress.json";
  const int rc = run_exe({"run", scene, "--out", base + "/stopped", "-q", "--threads", "1", "--progress-file", progress},
                         progress);
  ASSERT_EQ(rc, 128 + SIGTERM);
  ASSERT_TRUE(std::filesystem::exists(base + "/stopped/checkpoint.bin"));
  ASSERT_EQ(run_exe({"run", "--resume", base + "/stopped", "-q", "--threads", "1"}), 0);
  const auto a = results_only(read_json_file(base + "/straight/summary.json", "summary"));
  const auto b = results_only(read_json_file(base + "/stopped/summary.json", "summary"));
  EXPECT_EQ(a.dump(), b.dump());
  // Resuming a finished run does nothing and succeeds.
  EXPECT_EQ(run_exe({"run", "--resume", base + "/stopped", "-q"}), 0);
}
