#pragma once
// Helpers for the campaign tests: tiny scenes and campaigns (a job takes well under a
// second), scratch directories, the grains executable as a child process, and store dumps
// for comparing two campaigns' results.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "campaign/sqlite_db.hpp"

namespace grains::campaign::testing {

namespace fs = std::filesystem;

// A scratch directory removed at the end of the test.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("grains_" + tag + "_" + std::string(info ? info->name() : "x") + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string path(const std::string& name = "") const { return name.empty() ? path_.string() : (path_ / name).string(); }

 private:
  fs::path path_;
};

// N = 100 bidisperse spheres, fixed volume; measure_strain sets the run's length:
// 0.05 takes a few hundredths of a second at shear rate 1e-2, 0.3 about a tenth at 1e-3.
inline nlohmann::json tiny_scene(double measure_strain = 0.05) {
  return {
      {"particles",
       {{"count", 100}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1},
        {"preparation", {{"grow_steps", 500}, {"relax_steps", 200}}}}},
      {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
      {"protocol", {{"type", "fixed_volume"}, {"phi", 0.58}, {"shear_rate", 0.01}}},
      {"run", {{"dt", 0.1}, {"transient_strain", 0.02}, {"measure_strain", measure_strain}, {"sample_every_strain", 0.005}}},
  };
}

// 2 phi x 2 shear rates x `seeds` seeds.
inline nlohmann::json tiny_campaign(const std::string& name, int seeds = 2, double measure_strain = 0.05,
                                    std::vector<double> shear_rates = {0.005, 0.01}) {
  return {{"name", name},
          {"base_scene", tiny_scene(measure_strain)},
          {"axes", {{{"path", "protocol.phi"}, {"values", {0.56, 0.58}}}, {{"path", "protocol.shear_rate"}, {"values", shear_rates}}}},
          {"seeds", seeds},
          {"resources", {{"concurrent_jobs", 2}, {"threads_per_job", 1}}}};
}

inline std::string write_json(const std::string& path, const nlohmann::json& j) {
  std::ofstream(path) << j.dump(2) << "\n";
  return path;
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The grains executable as a child process, output to files.
class GrainsProcess {
 public:
  GrainsProcess(const std::vector<std::string>& args, const std::string& out_prefix)
      : out_(out_prefix + ".out"), err_(out_prefix + ".err") {
    std::vector<std::string> text{GRAINS_EXE};
    text.insert(text.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : text) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::fflush(nullptr);  // or the child's freopen writes the parent's buffered output again
    pid_ = ::fork();
    if (pid_ == 0) {
      std::FILE* o = std::freopen(out_.c_str(), "w", stdout);
      std::FILE* e = std::freopen(err_.c_str(), "w", stderr);
      (void)o;
      (void)e;
      ::execv(GRAINS_EXE, argv.data());
      ::_exit(127);
    }
  }
  ~GrainsProcess() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  pid_t pid() const { return pid_; }
  void signal(int sig) const { ::kill(pid_, sig); }
  // Exit code, or 128 + signal.
  int wait() {
    if (waited_) return status_;
    int st = 0;
    while (::waitpid(pid_, &st, 0) < 0 && errno == EINTR) {
    }
    waited_ = true;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return status_;
  }
  std::string out() const { return read_text(out_); }
  std::string err() const { return read_text(err_); }

 private:
  std::string out_, err_;
  pid_t pid_ = -1;
  bool waited_ = false;
  int status_ = -1;
};

// Runs grains to completion; returns the exit code and fills out/err.
inline int run_grains(const std::vector<std::string>& args, const std::string& out_prefix, std::string* out = nullptr,
                      std::string* err = nullptr) {
  GrainsProcess p(args, out_prefix);
  const int rc = p.wait();
  if (out) *out = p.out();
  if (err) *err = p.err();
  return rc;
}

inline std::vector<std::vector<std::string>> rows(Database& db, const std::string& sql) {
  std::vector<std::vector<std::string>> out;
  Statement st = db.prepare(sql);
  while (st.step()) {
    std::vector<std::string> r;
    for (int c = 0; c < st.column_count(); ++c) r.push_back(st.is_null(c) ? "NULL" : st.text(c));
    out.push_back(std::move(r));
  }
  return out;
}

inline std::string integrity(const std::string& db_path) {
  Database db(db_path, Database::Mode::ReadOnly);
  return db.scalar_text("PRAGMA integrity_check").value_or("");
}

// Everything a campaign computed, without timings: per-job results, the summaries' physical
// fields and the stored time series (but its cpu_seconds column). Text of the exact values.
inline std::map<std::string, std::vector<std::vector<std::string>>> results_dump(const std::string& db_path) {
  Database db(db_path, Database::Mode::ReadOnly);
  std::map<std::string, std::vector<std::vector<std::string>>> out;
  out["results"] = rows(db,
                        "SELECT job_id, quantity, printf('%.17g', mean), printf('%.17g', stderr), "
                        "printf('%.17g', effective_samples), printf('%.17g', correlation_strain), converged, derived "
                        "FROM results ORDER BY job_id, quantity");
  out["summaries"] = rows(db,
                          "SELECT job_id, outcome, n_particles, steps, samples, printf('%.17g', strain), "
                          "printf('%.17g', measured_strain) FROM job_summaries ORDER BY job_id");
  std::vector<std::string> cols;
  Statement st = db.prepare("SELECT name FROM pragma_table_info('timeseries') WHERE name != 'cpu_seconds'");
  while (st.step()) cols.push_back("quote(\"" + st.text(0) + "\")");
  std::string sel;
  for (const std::string& c : cols) sel += (sel.empty() ? "" : ", ") + c;
  out["timeseries"] = rows(db, "SELECT " + sel + " FROM timeseries ORDER BY job_id, row");
  out["jobs"] = rows(db, "SELECT job_id, state_point_id, seed, state FROM jobs ORDER BY job_id");
  return out;
}

// Polls until pred() or timeout; true if pred() held.
template <class Pred>
bool eventually(Pred pred, double seconds = 30) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

}  // namespace grains::campaign::testing
