#pragma once
// A scene: everything one realisation needs, read from JSON that has been validated against
// schemas/scene.schema.json and checked for physical sense (stable time step, box large
// enough for the minimum image, fractions that sum to one). Parts the JSON does not name
// are absent here too (std::optional) and are not built.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scene/protocol_spec.hpp"

namespace grains {

struct Scene {
  struct Particles {
    int count = 0;
    std::vector<double> radii;
    std::vector<double> number_fractions;
    std::uint64_t seed = 0;
    double density = 1.0;
    double initial_phi = 0.05;
    long grow_steps = 20000;
    long relax_steps = 5000;
  } particles;

  std::array<double, 3> aspect{1, 1, 1};

  struct Contact {
    double stiffness = 1, friction = 0.5, restitution = 0.5;
    double tangential_stiffness_ratio = 2.0 / 7.0, tangential_damping_ratio = 2.0 / 7.0;
  } contact;

  ProtocolSpec protocol;  // each protocol's own parameters (scene/protocol_spec.hpp)

  struct Run {
    double dt = 0.01;
    bool dt_chosen = false;  // true: the engine chose dt from the contact time (run.dt absent)
    double transient_strain = 1, measure_strain = 4, sample_every_strain = 0.01;
    double skin = 0.3;
    double progress_every_seconds = 10;
    double target_relative_error = 0;          // 0: none
    std::vector<std::string> target_quantities;
    double max_strain = 0;                     // with a target error
  } run;

  struct Lubrication {
    double viscosity = 1.0, h_min = 1e-3, h_max = 0.05;
    std::string scheme = "implicit";  // implicit | explicit
    std::string implicit_solve = "once_per_step";  // once_per_step | each_half_kick
    std::string preconditioner = "block_jacobi";   // block_jacobi | gauss_seidel
    double tolerance = 1e-2;
    bool stokes_drag = false;
    bool log_terms = false;  // the log-order normal, tangential and rotational terms
  };
  std::optional<Lubrication> lubrication;  // absent: dry

  // Banding profiles and trajectory snapshots (engine/observables/profiles, io/snapshot_writer).
  struct ProfileSettings {
    int bins = 10;
    bool y = true, z = true;  // axis "y" | "z" | "both"
    double every_strain = 0.01;
  };
  struct SnapshotSettings {
    double every_strain = 0.5;
    std::string format = "extxyz";  // extxyz | lammps_dump
  };
  struct Observables {
    bool energy_balance = false;
    std::optional<ProfileSettings> profiles;    // absent: not computed
    std::optional<SnapshotSettings> snapshots;  // absent: not written
  } observables;

  int threads = 1;

  nlohmann::json json;  // the scene as run: normalised, defaults filled in

  // Derived numbers used by the checks and the engine.
  double max_radius() const;
  double min_radius() const;
  std::array<double, 3> box_lengths() const;  // from N, phi and the aspect ratios
  // Species counts for the requested fractions (largest remainder, so they sum to N).
  std::vector<int> species_counts() const;
};

// Parses, validates and checks a scene. Throws InputError naming the field and allowed range.

Scene load_scene(const nlohmann::json& doc);
Scene load_scene_file(const std::string& path);

// Time-step limits of the stiffest contact term, for the check, the default and diagnostics.
struct TimeStepLimits {
  double contact_time;  // duration of the shortest binary collision
  double critical;      // explicit integration is unstable above this
  double recommended;   // the largest accurate dt: contact_time / kStepsPerContact
};
// The default time step is contact_time / kStepsPerContact: the time-step study (results/timestep,
// docs/timestep.md) found mu flat up to t_c/12 and phi at fixed Sigma_yy falling slightly with dt
// (at most 2.5 sigma); at t_c/100 the extrapolated phi bias is 0.5-2 ensemble error bars.
inline constexpr double kStepsPerContact = 100.0;
TimeStepLimits contact_time_step_limits(const Scene& scene);
TimeStepLimits contact_time_step_limits(double min_radius, double density, double stiffness, double restitution,
                                        double tangential_stiffness_ratio);

// Fills in what the schema's defaults cannot: the fixed-normal-stress controller's own
// defaults and, when run.dt is absent, the time step chosen from the contact time (then
// run.dt_rule says how). Idempotent; load_scene and the campaign's job identity both use it.
// Leaves a document it cannot read alone (the validator names the problem).
void complete_scene_defaults(nlohmann::json& doc);
// The chosen time step of a (schema-normalised) scene document: contact-time rule, wet limits.
double default_time_step(const nlohmann::json& doc);

// Things that are allowed but doubtful (dt above the accuracy guideline, a wet scene far from
// the viscous limit, ...), each naming the field; the runner prints them and the summary
// keeps them.
std::vector<std::string> scene_warnings(const Scene& scene);

// Explicit lubrication: the largest stable dt for the stiffest pair at h_min.
double explicit_lubrication_time_step_limit(const Scene& scene);

}  // namespace grains
