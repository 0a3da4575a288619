#pragma once
// Drives one realisation from a scene to its results: preparation, the transient, the
// measured window with a sample every sample_every_strain, the progress line, and the
// outputs DIR/timeseries.csv and DIR/summary.json.
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/scene.hpp"
#include "simulation.hpp"

namespace grains {

struct RunOptions {
  std::string out_dir;           // where timeseries.csv and summary.json go ("" = nowhere)
  int threads = 0;               // 0: the scene's
  bool progress = true;          // progress line on stderr
};

class Runner {
 public:
  Runner(const Scene& scene, RunOptions options);

  // Runs to the end of the measured window and returns the summary (also written to disk).
  nlohmann::json run();

  Simulation& simulation() { return sim_; }
  const std::vector<Sample>& samples() const { return samples_; }

 private:
  void take_sample();
  void progress(bool final);
  nlohmann::json summary() const;
  void open_timeseries();
  void write_row(const Sample& s, bool measured);

  Scene scene_;
  RunOptions opt_;
  Simulation sim_;
  std::vector<Sample> samples_;  // measured window only
  long next_sample_ = 1;         // index k of the next sample at strain k * sample_every_strain
  long total_samples_ = 0;
  double wall_start_ = 0, cpu_start_ = 0;
  double wall_prepare_ = 0;
  double last_progress_ = 0;
  long steps_at_start_ = 0;
  std::unique_ptr<std::ofstream> timeseries_;
};

// Process CPU seconds (all threads) and a monotonic wall clock.
double cpu_seconds();
double wall_seconds();

}  // namespace grains
