#pragma once
// A scene's protocol: each protocol's own parameters, as its branch of schemas/scene.schema.json
// (protocol.oneOf) names them, and the answers to what the rest of the code asks of a protocol
// (its imposed shear rate, the phi its packing is prepared at, the stress it holds, the default
// quantities of its curves). The one place that knows the protocols' field names: the engine's
// scene (load_scene), the controllers (protocols/), campaign/ and analysis/ (via
// campaign/job_parameters) all read them from here.
//
// A new protocol adds a struct here, its alternative in ProtocolSpec::Params, and a case in each
// function of protocol_spec.cpp (the compiler names any that is missing: they are std::visit).
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace grains {

enum class ProtocolType { FixedVolume, FixedNormalStress, FixedShearStress };

// Each field's default is its schema default (a test checks it): what a stored or partial
// protocol object that lacks it is read as (ProtocolSpec::read).

// Fixed volume fraction and shear rate (MODEL.md: fixed-volume protocol).
struct FixedVolumeSpec {
  static constexpr ProtocolType type = ProtocolType::FixedVolume;
  static constexpr const char* name = "fixed_volume";
  double phi = 0;         // protocol.phi
  double shear_rate = 0;  // protocol.shear_rate, 1/tau_I
};

// Fixed normal stress Sigma_yy by volume feedback at an imposed shear rate.
struct FixedNormalStressSpec {
  static constexpr ProtocolType type = ProtocolType::FixedNormalStress;
  static constexpr const char* name = "fixed_normal_stress";
  double start_phi = 0.58;  // protocol.start_phi: the packing's phi before the controller acts
  double shear_rate = 0;  // protocol.shear_rate
  double sigma_yy = 0;    // protocol.sigma_yy: the set point
  // "relative" (d ln V / d strain = gain_per_strain * error) or "paper" (V += gain dt error each
  // step); see protocols/fixed_normal_stress.hpp. Each controller's gains, with their defaults
  // (the schema leaves them to the engine, because they depend on the controller):
  std::string controller = "relative";
  double gain = 0.1, startup_gain = 10.0;                   // "paper": alpha, a^3/tau_I
  double gain_per_strain = 0.4, startup_gain_per_strain = 2.0;  // "relative"
  long control_every_steps = 0;  // 0: the controller's default interval
  double startup_tolerance = 0.05, startup_max_strain = 2.0;
  bool paper() const { return controller == "paper"; }
};

// Fixed shear stress Sigma_xy by shear-rate feedback at fixed volume.
struct FixedShearStressSpec {
  static constexpr ProtocolType type = ProtocolType::FixedShearStress;
  static constexpr const char* name = "fixed_shear_stress";
  double phi = 0;                 // protocol.phi
  double initial_shear_rate = 1e-4;  // protocol.initial_shear_rate
  double sigma_xy = 0;               // protocol.sigma_xy: the set point
  double gain = 1e-3;
  double arrest_fraction = 0.01, arrest_window_strain = 0.2;
};

class ProtocolSpec {
 public:
  using Params = std::variant<FixedVolumeSpec, FixedNormalStressSpec, FixedShearStressSpec>;

  ProtocolSpec() = default;  // fixed volume, all zero
  ProtocolSpec(FixedVolumeSpec p) : p_(p) {}
  ProtocolSpec(FixedNormalStressSpec p) : p_(std::move(p)) {}
  ProtocolSpec(FixedShearStressSpec p) : p_(p) {}

  // From a scene's "protocol" object as the schema normalised it (load_scene). Throws InputError
  // naming the field: an unknown type, a missing field, the other controller's gains.
  static ProtocolSpec from_json(const nlohmann::json& protocol);
  // From a stored or partial one (campaign/, analysis/): the fields it lacks take their defaults
  // (0 for a rate, phi or set point); none when it names no known protocol. The other
  // controller's gains are still an error (InputError), except that the paper's gains with no
  // controller (a scene stored before the relative controller existed) read as controller "paper".
  static std::optional<ProtocolSpec> read(const nlohmann::json& protocol);
  // The fields from_json filled in (the controller's gains), written into the document where it
  // lacks them, so that the scene as run names them (and a job's identity does not change).
  void complete_json(nlohmann::json& protocol) const;

  ProtocolType type() const;
  const char* name() const;
  // The imposed shear rate; fixed_shear_stress: the initial one. And the scene field it is in.
  double shear_rate() const;
  const char* shear_rate_field() const;
  // The volume fraction the packing is prepared at (fixed_normal_stress: start_phi).
  double packing_phi() const;
  // The stress the protocol holds ("sigma_yy", "sigma_xy"; "" for fixed volume), its set point.
  const char* held_stress() const;
  double held_set_point() const;
  // The quantities its curves are made of: what its progress line shows with running errors and
  // what a target-error stop watches unless run.target_quantities says otherwise.
  std::vector<std::string> default_target_quantities() const;

  template <class P> bool is() const { return std::holds_alternative<P>(p_); }
  template <class P> const P& get() const { return std::get<P>(p_); }
  template <class P> P& get() { return std::get<P>(p_); }
  template <class P> const P* get_if() const { return std::get_if<P>(&p_); }
  const Params& params() const { return p_; }

 private:
  Params p_;
};

}  // namespace grains
