#include "scene/protocol_spec.hpp"

#include "core/error.hpp"
#include "core/overloaded.hpp"

namespace grains {

namespace {

[[noreturn]] void fail(const std::string& field, const std::string& msg) {
  throw InputError("invalid scene:\n  scene.protocol." + field + ": " + msg);
}

// How strictly a protocol object is read: a scene to run needs every field its branch of the
// schema fills in; a stored or partial one (campaign/, analysis/) gets the defaults for those
// it lacks.
enum class Reading { Strict, Lenient };

// Reads field into value; when it is absent, a strict reading fails naming it and a lenient one
// leaves value at its default. (Fields the schema leaves to the engine, such as the controller's
// gains, are always read leniently.)
template <class T> void field_into(const nlohmann::json& pr, const char* field, Reading reading, T& value) {
  const auto it = pr.find(field);
  if (it == pr.end() || it->is_null()) {
    if (reading == Reading::Lenient) return;
    fail(field, "missing (required by protocol " + pr.value("type", std::string("?")) + ")");
  }
  value = it->get<T>();
}

FixedNormalStressSpec fixed_normal_stress(const nlohmann::json& pr, Reading r) {
  FixedNormalStressSpec p;
  field_into(pr, "start_phi", r, p.start_phi);
  field_into(pr, "shear_rate", r, p.shear_rate);
  field_into(pr, "sigma_yy", r, p.sigma_yy);
  field_into(pr, "controller", Reading::Lenient, p.controller);
  // A stored scene from before the relative controller has the paper's gains and no controller
  // field: the paper's law was the only one, so that is what it ran.
  if (r == Reading::Lenient && pr.value("controller", nlohmann::json()).is_null() &&
      (pr.contains("gain") || pr.contains("startup_gain")))
    p.controller = "paper";
  const bool paper = p.paper();
  // Each controller has its own gains; the other's are an error, not silently ignored.
  for (const char* f : paper ? std::vector<const char*>{"gain_per_strain", "startup_gain_per_strain"}
                             : std::vector<const char*>{"gain", "startup_gain"})
    if (pr.contains(f))
      fail(f, std::string("belongs to the ") + (paper ? "\"relative\"" : "\"paper\"") +
                       " controller, but controller is \"" + p.controller + "\"; allowed: " +
                       (paper ? "gain and startup_gain (a^3/tau_I)"
                              : "gain_per_strain and startup_gain_per_strain, or controller \"paper\" for the paper's alpha"));
  if (paper) {
    field_into(pr, "gain", Reading::Lenient, p.gain);
    field_into(pr, "startup_gain", Reading::Lenient, p.startup_gain);
  } else {
    field_into(pr, "gain_per_strain", Reading::Lenient, p.gain_per_strain);
    field_into(pr, "startup_gain_per_strain", Reading::Lenient, p.startup_gain_per_strain);
  }
  field_into(pr, "control_every_steps", Reading::Lenient, p.control_every_steps);
  if (paper && pr.contains("control_every_steps") && p.control_every_steps != 1)
    fail("control_every_steps", "got " + std::to_string(p.control_every_steps) +
                     "; allowed: 1 with controller \"paper\" (the paper's law acts every step)");
  field_into(pr, "startup_tolerance", r, p.startup_tolerance);
  field_into(pr, "startup_max_strain", r, p.startup_max_strain);
  return p;
}

std::optional<ProtocolSpec> parse(const nlohmann::json& pr, Reading r) {
  if (!pr.is_object()) {
    if (r == Reading::Lenient) return std::nullopt;
    throw InputError("invalid scene:\n  scene.protocol: must be an object");
  }
  std::string type;
  field_into(pr, "type", r, type);
  if (type == FixedVolumeSpec::name) {
    FixedVolumeSpec p;
    field_into(pr, "phi", r, p.phi);
    field_into(pr, "shear_rate", r, p.shear_rate);
    return p;
  }
  if (type == FixedNormalStressSpec::name) return fixed_normal_stress(pr, r);
  if (type == FixedShearStressSpec::name) {
    FixedShearStressSpec p;
    field_into(pr, "phi", r, p.phi);
    field_into(pr, "initial_shear_rate", r, p.initial_shear_rate);
    field_into(pr, "sigma_xy", r, p.sigma_xy);
    field_into(pr, "gain", r, p.gain);
    field_into(pr, "arrest_fraction", r, p.arrest_fraction);
    field_into(pr, "arrest_window_strain", r, p.arrest_window_strain);
    return p;
  }
  if (r == Reading::Lenient) return std::nullopt;
  fail("type", "got \"" + type + "\"; allowed: one of fixed_volume, fixed_normal_stress, fixed_shear_stress");
}

}  // namespace

ProtocolSpec ProtocolSpec::from_json(const nlohmann::json& protocol) { return *parse(protocol, Reading::Strict); }

std::optional<ProtocolSpec> ProtocolSpec::read(const nlohmann::json& protocol) {
  try {
    return parse(protocol, Reading::Lenient);
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;  // a field of the wrong type
  }
}

void ProtocolSpec::complete_json(nlohmann::json& pr) const {
  const auto fill = [&pr](const char* field, double value) {
    if (!pr.contains(field)) pr[field] = value;
  };
  if (const auto* p = get_if<FixedNormalStressSpec>()) {
    if (p->paper()) {
      fill("gain", p->gain);
      fill("startup_gain", p->startup_gain);
    } else {
      fill("gain_per_strain", p->gain_per_strain);
      fill("startup_gain_per_strain", p->startup_gain_per_strain);
    }
  }
}

ProtocolType ProtocolSpec::type() const {
  return std::visit([](const auto& p) { return std::decay_t<decltype(p)>::type; }, p_);
}

const char* ProtocolSpec::name() const {
  return std::visit([](const auto& p) { return std::decay_t<decltype(p)>::name; }, p_);
}

double ProtocolSpec::shear_rate() const {
  return std::visit(Overloaded{[](const FixedVolumeSpec& p) { return p.shear_rate; },
                               [](const FixedNormalStressSpec& p) { return p.shear_rate; },
                               [](const FixedShearStressSpec& p) { return p.initial_shear_rate; }},
                    p_);
}

const char* ProtocolSpec::shear_rate_field() const {
  return std::visit(Overloaded{[](const FixedVolumeSpec&) { return "shear_rate"; },
                               [](const FixedNormalStressSpec&) { return "shear_rate"; },
                               [](const FixedShearStressSpec&) { return "initial_shear_rate"; }},
                    p_);
}

double ProtocolSpec::packing_phi() const {
  return std::visit(Overloaded{[](const FixedVolumeSpec& p) { return p.phi; },
                               [](const FixedNormalStressSpec& p) { return p.start_phi; },
                               [](const FixedShearStressSpec& p) { return p.phi; }},
                    p_);
}

const char* ProtocolSpec::held_stress() const {
  return std::visit(Overloaded{[](const FixedVolumeSpec&) { return ""; },
                               [](const FixedNormalStressSpec&) { return "sigma_yy"; },
                               [](const FixedShearStressSpec&) { return "sigma_xy"; }},
                    p_);
}

double ProtocolSpec::held_set_point() const {
  return std::visit(Overloaded{[](const FixedVolumeSpec&) { return 0.0; },
                               [](const FixedNormalStressSpec& p) { return p.sigma_yy; },
                               [](const FixedShearStressSpec& p) { return p.sigma_xy; }},
                    p_);
}

std::vector<std::string> ProtocolSpec::default_target_quantities() const {
  return std::visit(
      Overloaded{[](const FixedVolumeSpec&) { return std::vector<std::string>{"sigma_xy", "sigma_yy"}; },
                 [](const FixedNormalStressSpec&) { return std::vector<std::string>{"mu", "phi"}; },
                 [](const FixedShearStressSpec&) { return std::vector<std::string>{"shear_rate", "sigma_yy"}; }},
      p_);
}

}  // namespace grains
