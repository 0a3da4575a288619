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

namespace grains {

enum class ProtocolType { FixedVolume };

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

  struct Protocol {
    ProtocolType type = ProtocolType::FixedVolume;
    double phi = 0;          // fixed_volume: the volume fraction
    double shear_rate = 0;   // imposed shear rate (1/tau_I)
  } protocol;

  struct Run {
    double dt = 0.01;
    double transient_strain = 1, measure_strain = 4, sample_every_strain = 0.01;
    double skin = 0.3;
    double progress_every_seconds = 10;
  } run;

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

// Time-step limits of the stiffest contact term, for the check and for diagnostics.
struct TimeStepLimits {
  double contact_time;  // duration of the shortest binary collision
  double critical;      // explicit integration is unstable above this
  double recommended;   // contact_time / 50
};
TimeStepLimits contact_time_step_limits(const Scene& scene);

}  // namespace grains
