#pragma once
// The cost of a job before it runs (issue 14): CPU seconds from a model of this engine,
//   cpu = N [ prepare_steps * prepare_ns
//             + steps * (step_ns(phi) + build_ns * builds_per_strain(phi) * strain_per_step)
//             + samples * sample_ns ] * wet_factor(if wet) * threads / speedup(threads) * 1e-9,
// with steps from the strains, the shear rate and dt, phi the scene's (fixed volume, fixed shear
// stress) or estimated from Sigma_yy and the inertial number (fixed normal stress: the frictional
// phi(I, Sigma_yy) of results/fig1_small). `grains campaign calibrate` measures the coefficients
// on this machine (a few short runs, N = 2000) and writes them to a cost model file; without one
// the numbers measured on the reference machine (docs/campaign.md) are used and say so.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace grains::campaign {

struct CostModel {
  std::string source = "reference";  // "reference" or the file it was read from
  std::string host, calibrated_utc;
  int calibration_particles = 2000;
  std::vector<std::pair<double, double>> step_ns;            // (phi, ns per particle-step), dry, one thread
  std::vector<std::pair<double, double>> builds_per_strain;  // (phi, neighbour builds per unit strain)
  double build_ns = 0;    // per particle and neighbour build
  double sample_ns = 0;   // per particle and sample
  double prepare_ns = 0;  // per particle and preparation step
  double wet_factor = 1;  // wet (implicit lubrication) over dry step cost
  double two_thread_speedup = 1;  // wall-time speed-up of two threads over one (CPU = threads x wall)

  static CostModel reference();
  // GRAINS_COST_MODEL, else $XDG_CONFIG_HOME/grains/cost_model.json, else ~/.config/grains/cost_model.json.
  static std::string default_path();
  // The model at path; an empty path: default_path() if it exists, else reference().
  static CostModel load(const std::string& path = "");
  nlohmann::json to_json() const;
  static CostModel from_json(const nlohmann::json& j, const std::string& source);
};

// The steps a job takes (the same count the scheduler's work estimate uses).
struct JobSteps {
  double prepare = 0;  // packing steps
  double run = 0;      // time steps of start-up (estimated), transient and measurement
  double samples = 0;
  double strain = 0;   // strain of the run steps
  double strain_per_step = 0;
};
// nullopt when the scene lacks what the count needs (no dt, no rate).
std::optional<JobSteps> job_steps(const nlohmann::json& scene);

struct JobCost {
  JobSteps steps;
  double phi = 0;                   // the volume fraction the cost was evaluated at
  double ns_per_particle_step = 0;  // of the run steps, rebuilds included, threads folded in
  double cpu_seconds = 0;
  double wall_seconds = 0;          // cpu / threads
};
std::optional<JobCost> predict_cost(const CostModel& model, const nlohmann::json& scene);

// The frictional phi(I, Sigma_yy) used for fixed-normal-stress jobs (fit to results/fig1_small).
double estimated_phi(double sigma_yy, double inertial_number);

// Measures a model on this machine: prepares and shears N-particle states at a few phi. The
// costs are this process's CPU time, so a calibration on a busy machine still predicts CPU
// seconds; only the two-thread speed-up is a ratio of wall times.
CostModel calibrate(int particles, std::ostream* progress);

// Wall time of jobs on `slots` concurrent slots, longest first onto the least loaded slot.
double scheduled_wall_seconds(std::vector<double> job_wall_seconds, int slots);

}  // namespace grains::campaign
