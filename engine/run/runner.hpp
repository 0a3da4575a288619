#pragma once
// Drives one realisation from a scene to its results: preparation, the controller's start-up
// (if any), the transient, the measured window with a sample every sample_every_strain, and
// the stop rule (measured strain reached, target error reached, maximum strain, or flow
// arrest). Shows a progress line, writes DIR/scene.json, DIR/timeseries.csv (and, when the scene
// asks, DIR/profiles_{y,z}.csv and DIR/snapshots.*) and, at the end, DIR/summary.json;
// checkpoints DIR/checkpoint.bin every few minutes and on SIGINT/SIGTERM.
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/scene.hpp"
#include "simulation.hpp"

namespace grains {

class ProfileRecorder;  // observables/profiles.hpp
class SnapshotWriter;   // io/snapshot_writer.hpp

struct RunOptions {
  std::string out_dir;             // "" = no files (tests)
  int threads = 0;                 // 0: the scene's
  bool progress = true;            // progress line on stderr
  double checkpoint_minutes = 5;   // periodic checkpoints (0: only when stopped by a signal)
  std::string progress_file;       // rewritten atomically with a JSON progress record
};

enum class Outcome { Running, Completed, TargetErrorReached, MaxStrainReached, Arrested };
const char* outcome_name(Outcome o);

class Runner {
 public:
  Runner(const Scene& scene, RunOptions options);
  ~Runner();

  // A fresh run to the end; returns the summary (also written to DIR/summary.json).
  nlohmann::json run();
  // Continues from DIR/checkpoint.bin (refused if it is from another version or scene).
  nlohmann::json resume();

  // Stop after this many steps (tests of checkpointing): the run checkpoints and throws
  // Interrupted(0) as if signalled.
  void stop_after_steps(long steps) { stop_after_steps_ = steps; }

  Simulation& simulation() { return sim_; }
  const std::vector<Sample>& samples() const { return samples_; }

  static std::string checkpoint_path(const std::string& dir) { return dir + "/checkpoint.bin"; }

 private:
  enum class Phase : int { Startup = 0, Transient = 1, Measure = 2 };
  struct State {  // the runner's part of a checkpoint
    long next_sample = 1;
    long total_samples = 0;
    int phase = 0;
    double measure_start = 0;   // strain at which the measured window began
    double cpu_used = 0;        // CPU seconds of earlier sessions
    double wall_used = 0;
    double prepare_wall = 0;
    std::uint64_t timeseries_bytes = 0;
    int resumes = 0;
    long steps_at_session_start = 0;
  };

  nlohmann::json loop();
  void take_sample();
  void update_phase();
  bool finished();
  void progress(bool final);
  void write_checkpoint();
  nlohmann::json summary() const;
  void open_timeseries(bool append);
  std::string canonical_scene() const;
  double cpu_now() const;
  double wall_now() const;

  Scene scene_;
  RunOptions opt_;
  Simulation sim_;
  State st_;
  Outcome outcome_ = Outcome::Running;
  std::vector<Sample> samples_;  // measured window only
  double session_cpu_start_ = 0, session_wall_start_ = 0;
  double last_progress_ = 0, last_checkpoint_ = 0;
  long stop_after_steps_ = -1;
  std::unique_ptr<std::ofstream> timeseries_;
  std::unique_ptr<ProfileRecorder> profiles_;  // scene observables.profiles, else null
  std::unique_ptr<SnapshotWriter> snapshots_;  // scene observables.snapshots, else null
};

// Process CPU seconds (all threads) and a monotonic wall clock.
double cpu_seconds();
double wall_seconds();

}  // namespace grains
