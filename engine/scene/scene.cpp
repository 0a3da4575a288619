#include "scene/scene.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <numeric>
#include <sstream>

#include "contact/hookean_contact.hpp"
#include "core/error.hpp"
#include "lubrication/squeeze_lubrication.hpp"
#include "lubrication/tangential_lubrication.hpp"
#include "scene/schema_validator.hpp"

namespace grains {

double Scene::max_radius() const { return *std::max_element(particles.radii.begin(), particles.radii.end()); }
double Scene::min_radius() const { return *std::min_element(particles.radii.begin(), particles.radii.end()); }

std::vector<int> Scene::species_counts() const {
  const std::size_t ns = particles.radii.size();
  std::vector<int> counts(ns);
  std::vector<std::pair<double, std::size_t>> rem;
  int assigned = 0;
  for (std::size_t s = 0; s < ns; ++s) {
    const double exact = particles.number_fractions[s] * particles.count;
    counts[s] = static_cast<int>(std::floor(exact));
    assigned += counts[s];
    rem.emplace_back(exact - counts[s], s);
  }
  std::stable_sort(rem.begin(), rem.end(), [](auto& a, auto& b) { return a.first > b.first; });
  for (std::size_t k = 0; assigned < particles.count; ++k, ++assigned) ++counts[rem[k % ns].second];
  return counts;
}

std::array<double, 3> Scene::box_lengths() const {
  const std::vector<int> counts = species_counts();
  double vs = 0;
  for (std::size_t s = 0; s < counts.size(); ++s)
    vs += counts[s] * 4.0 / 3.0 * std::numbers::pi * std::pow(particles.radii[s], 3);
  const double volume = vs / protocol.packing_phi();
  const double unit = std::cbrt(volume / (aspect[0] * aspect[1] * aspect[2]));
  return {unit * aspect[0], unit * aspect[1], unit * aspect[2]};
}

TimeStepLimits contact_time_step_limits(double r, double density, double k, double restitution, double kt_ratio) {
  // Stiffest pair: the two lightest particles. Normal and tangential modes share the
  // frequency when k_t/k = 2/7 = m_t/m_eff; otherwise take the faster one.
  const double m = density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const double meff = 0.5 * m;
  const double wn = std::sqrt(k / meff);
  const double wt = std::sqrt(kt_ratio * k / (2.0 / 7.0 * meff));
  const double w = std::max(wn, wt);
  const double zeta = HookeanContact::damping_for_restitution(restitution) / 2.0;
  const double wd = w * std::sqrt(std::max(1e-12, 1.0 - zeta * zeta));
  TimeStepLimits l;
  l.contact_time = std::numbers::pi / wd;
  // Leapfrog on a damped oscillator is stable for dt < 2/w (sqrt(1+zeta^2) - zeta).
  l.critical = 2.0 / w * (std::sqrt(1.0 + zeta * zeta) - zeta);
  l.recommended = l.contact_time / kStepsPerContact;
  return l;
}

TimeStepLimits contact_time_step_limits(const Scene& s) {
  return contact_time_step_limits(s.min_radius(), s.particles.density, s.contact.stiffness, s.contact.restitution,
                                  s.contact.tangential_stiffness_ratio);
}

namespace {
// The implicit lubrication scheme agrees with the explicit reference within the error bars up
// to dt = 0.04 tau_I = t_c / 116 (k = 1) and is biased low at twice that (docs/stability.md §2).
constexpr double kImplicitLubricationStepsPerContact = 116.0;
// Explicit lubrication: a quarter of the one-pair stability limit (a particle squeezed by
// several neighbours is unstable sooner; the same margin as the warning).
constexpr double kExplicitLubricationMargin = 0.25;
}  // namespace

double explicit_lubrication_time_step_limit(const Scene& s) {
  if (!s.lubrication) return INFINITY;
  // The lubrication code's own limit for the smallest pair (one formula, used by the engine).
  LubricationParams p;
  p.viscosity = s.lubrication->viscosity;
  p.h_min = s.lubrication->h_min;
  return s.lubrication->log_terms ? TangentialLubrication::explicit_time_step_limit(p, s.min_radius(), s.particles.density)
                                  : SqueezeLubrication::explicit_time_step_limit(p, s.min_radius(), s.particles.density);
}

namespace {
double chosen_time_step(const Scene& s) {
  const TimeStepLimits lim = contact_time_step_limits(s);
  double dt = lim.recommended;
  if (s.lubrication) {
    if (s.lubrication->scheme == "implicit")
      dt = std::min(dt, lim.contact_time / kImplicitLubricationStepsPerContact);
    else
      dt = std::min(dt, kExplicitLubricationMargin * explicit_lubrication_time_step_limit(s));
  }
  // Rounded down to 4 significant digits, as the decimal a reader sees (0.04655 for k = 1).
  const double p = std::pow(10.0, std::floor(std::log10(dt)) - 3);
  std::ostringstream o;
  o << std::setprecision(4) << std::floor(dt / p * (1 + 1e-12)) * p;
  return std::stod(o.str());
}

std::string time_step_rule(const Scene& s) {
  const TimeStepLimits lim = contact_time_step_limits(s);
  std::ostringstream o;
  o << "contact_time/" << kStepsPerContact;
  if (s.lubrication) {
    if (s.lubrication->scheme == "implicit")
      o << ", at most contact_time/" << kImplicitLubricationStepsPerContact << " (implicit lubrication)";
    else
      o << ", at most " << kExplicitLubricationMargin << " x the explicit lubrication limit";
  }
  o << "; contact_time " << lim.contact_time << ", contact_time/dt " << lim.contact_time / s.run.dt;
  return o.str();
}
}  // namespace

std::vector<std::string> scene_warnings(const Scene& s) {
  std::vector<std::string> w;
  const TimeStepLimits lim = contact_time_step_limits(s);
  std::ostringstream o;
  if (s.run.dt > lim.recommended * (1 + 1e-9)) {
    o << "scene.run.dt: " << s.run.dt << " is above the accurate range dt <= " << lim.recommended
      << " (contact time " << lim.contact_time << " / " << kStepsPerContact
      << ", from the time-step study in docs/timestep.md) for the stiffest contact; results may depend on dt";
    w.push_back(o.str());
    o.str("");
  }
  if (s.lubrication) {
    const double st = s.protocol.shear_rate() / s.lubrication->viscosity;
    if (st > 0.1) {
      o << "scene.lubrication.viscosity: the Stokes number gdot_d / eta = " << st
        << " is not small; the flow is not in the viscous limit";
      w.push_back(o.str());
      o.str("");
    }
    if (s.lubrication->scheme == "explicit") {
      const double limit = explicit_lubrication_time_step_limit(s);
      if (s.run.dt > 0.25 * limit) {
        o << "scene.run.dt: " << s.run.dt << " is within a factor 4 of the explicit lubrication limit " << limit
          << " for one pair; a particle squeezed by several neighbours is unstable sooner";
        w.push_back(o.str());
      }
    }
  }
  return w;
}

namespace {

void check(bool ok, const std::string& field, const std::string& msg) {
  if (!ok) throw InputError("invalid scene:\n  " + field + ": " + msg);
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

Scene load_scene(const nlohmann::json& input) {
  static const SchemaValidator validator("scene.schema.json");
  if (!input.is_object()) throw InputError("invalid scene: the top level must be a JSON object");
  nlohmann::json doc = input;
  // Twice: the first pass fills defaults as the schema writes them ("default": 10 at a number
  // field stays an integer), the second converts those to their type as well, so an omitted
  // default and an explicit one are the same scene.
  validator.normalize(doc);
  validator.normalize(doc);
  validator.validate(doc, "scene");

  Scene s;
  const auto& jp = doc["particles"];
  s.particles.count = jp["count"].get<int>();
  s.particles.radii = jp["radii"].get<std::vector<double>>();
  s.particles.number_fractions = jp["number_fractions"].get<std::vector<double>>();
  s.particles.seed = jp["seed"].get<std::uint64_t>();
  s.particles.density = jp["density"].get<double>();
  if (jp.contains("preparation")) {
    const auto& pr = jp["preparation"];
    s.particles.initial_phi = pr["initial_phi"].get<double>();
    s.particles.grow_steps = pr["grow_steps"].get<long>();
    s.particles.relax_steps = pr["relax_steps"].get<long>();
  }
  if (doc.contains("box")) {
    const auto a = doc["box"]["aspect"].get<std::vector<double>>();
    s.aspect = {a[0], a[1], a[2]};
  }
  const auto& jc = doc["contact"];
  s.contact.stiffness = jc["stiffness"].get<double>();
  s.contact.friction = jc["friction"].get<double>();
  s.contact.restitution = jc["restitution"].get<double>();
  s.contact.tangential_stiffness_ratio = jc["tangential_stiffness_ratio"].get<double>();
  s.contact.tangential_damping_ratio = jc["tangential_damping_ratio"].get<double>();

  s.protocol = ProtocolSpec::from_json(doc["protocol"]);
  s.protocol.complete_json(doc["protocol"]);

  const auto& jr = doc["run"];
  const bool dt_given = jr.contains("dt");
  if (dt_given) {
    s.run.dt = jr["dt"].get<double>();
    s.run.dt_chosen = jr.contains("dt_rule");  // a scene as run, whose dt the engine chose
  }
  s.run.transient_strain = jr["transient_strain"].get<double>();
  s.run.measure_strain = jr["measure_strain"].get<double>();
  s.run.sample_every_strain = jr["sample_every_strain"].get<double>();
  s.run.skin = jr["skin"].get<double>();
  s.run.progress_every_seconds = jr["progress_every_seconds"].get<double>();
  if (jr.contains("target_relative_error")) {
    s.run.target_relative_error = jr["target_relative_error"].get<double>();
    if (jr.contains("target_quantities")) {
      s.run.target_quantities = jr["target_quantities"].get<std::vector<std::string>>();
    } else {
      s.run.target_quantities = s.protocol.default_target_quantities();
    }
    s.run.max_strain = jr.contains("max_strain") ? jr["max_strain"].get<double>()
                                                 : s.run.transient_strain + 10 * s.run.measure_strain;
    check(s.run.max_strain >= s.run.transient_strain + s.run.measure_strain, "scene.run.max_strain",
          "got " + fmt(s.run.max_strain) + "; allowed: >= transient_strain + measure_strain = " +
              fmt(s.run.transient_strain + s.run.measure_strain));
  } else {
    check(!jr.contains("target_quantities") && !jr.contains("max_strain"), "scene.run",
          "target_quantities and max_strain need target_relative_error; allowed: set target_relative_error too");
  }
  s.threads = doc["threads"].get<int>();
  if (doc.contains("observables")) {
    const auto& jo = doc["observables"];
    s.observables.energy_balance = jo["energy_balance"].get<bool>();
    // Profiles and snapshots are taken on sampling steps: their interval is a whole number of samples.
    auto samples_between = [&](double every, const std::string& field) {
      const double k = every / s.run.sample_every_strain;
      check(k >= 1 - 1e-9 && std::fabs(k - std::round(k)) <= 1e-6 * k, field,
            "got " + fmt(every) + "; allowed: a whole multiple of run.sample_every_strain = " + fmt(s.run.sample_every_strain));
    };
    if (jo.contains("profiles")) {
      const auto& jp = jo["profiles"];
      Scene::ProfileSettings p;
      p.bins = jp["bins"].get<int>();
      const std::string axis = jp["axis"].get<std::string>();
      p.y = axis != "z";
      p.z = axis != "y";
      p.every_strain = jp["every_strain"].get<double>();
      samples_between(p.every_strain, "scene.observables.profiles.every_strain");
      s.observables.profiles = p;
    }
    if (jo.contains("snapshots")) {
      const auto& js = jo["snapshots"];
      Scene::SnapshotSettings sn;
      sn.every_strain = js["every_strain"].get<double>();
      sn.format = js["format"].get<std::string>();
      samples_between(sn.every_strain, "scene.observables.snapshots.every_strain");
      s.observables.snapshots = sn;
    }
  }
  if (doc.contains("lubrication")) {
    const auto& jl = doc["lubrication"];
    Scene::Lubrication l;
    l.viscosity = jl["viscosity"].get<double>();
    l.h_min = jl["h_min"].get<double>();
    l.h_max = jl["h_max"].get<double>();
    l.scheme = jl["scheme"].get<std::string>();
    l.implicit_solve = jl["implicit_solve"].get<std::string>();
    l.preconditioner = jl["preconditioner"].get<std::string>();
    l.tolerance = jl["tolerance"].get<double>();
    l.stokes_drag = jl["stokes_drag"].get<bool>();
    l.log_terms = jl["log_terms"].get<bool>();
    check(l.h_min < l.h_max, "scene.lubrication.h_min",
          "got " + fmt(l.h_min) + "; allowed: below h_max = " + fmt(l.h_max));
    check(l.h_max < s.run.skin, "scene.lubrication.h_max",
          "got " + fmt(l.h_max) + "; allowed: below run.skin = " + fmt(s.run.skin) +
              " (lubricated pairs must stay in the neighbour list)");
    s.lubrication = l;
  }

  if (!dt_given) {
    // No dt: the cheapest accurate one for this scene's stiffest contact (and its lubrication).
    s.run.dt = chosen_time_step(s);
    s.run.dt_chosen = true;
    doc["run"]["dt"] = s.run.dt;
    doc["run"]["dt_rule"] = time_step_rule(s);
  }

  // Checks the schema cannot express.
  check(s.particles.radii.size() == s.particles.number_fractions.size(), "scene.particles.number_fractions",
        "has " + std::to_string(s.particles.number_fractions.size()) + " entries but radii has " +
            std::to_string(s.particles.radii.size()) + "; allowed: one fraction per radius");
  const double fsum = std::accumulate(s.particles.number_fractions.begin(), s.particles.number_fractions.end(), 0.0);
  check(std::fabs(fsum - 1.0) < 1e-6, "scene.particles.number_fractions",
        "sums to " + fmt(fsum) + "; allowed: fractions that sum to 1");
  check(s.particles.initial_phi < s.protocol.packing_phi() || s.particles.grow_steps == 0, "scene.particles.preparation.initial_phi",
        "got " + fmt(s.particles.initial_phi) + "; allowed: below the target phi " + fmt(s.protocol.packing_phi()));
  // The time step first: everything else is measured in steps.
  const TimeStepLimits lim = contact_time_step_limits(s);
  check(s.run.dt <= lim.contact_time / 10, "scene.run.dt",
        "got " + fmt(s.run.dt) + ": a collision of the stiffest pair lasts " + fmt(lim.contact_time) +
            ", fewer than 10 steps (the explicit stability limit is " + fmt(lim.critical) +
            "; beyond t_c/10 the energy balance fails by more than 10%); allowed: dt <= " + fmt(lim.contact_time / 10) +
            ", recommended <= " + fmt(lim.recommended));
  const std::string rate_field = s.protocol.shear_rate_field();
  check(s.protocol.shear_rate() > 0, "scene.protocol." + rate_field,
        "got 0; allowed: > 0 for a sheared run (strain windows need shear)");
  const double steps_per_sample = s.run.sample_every_strain / (s.protocol.shear_rate() * s.run.dt);
  check(steps_per_sample >= 1, "scene.run.sample_every_strain",
        "got " + fmt(s.run.sample_every_strain) + ", less than one time step of strain (" +
            fmt(s.protocol.shear_rate() * s.run.dt) + "); allowed: >= " + rate_field + " * dt");

  const auto L = s.box_lengths();
  const double need = 2.0 * (2.0 * s.max_radius() + s.run.skin);
  for (int d = 0; d < 3; ++d) {
    check(L[d] > need, "scene.particles.count",
          "the box side L_" + std::string(1, "xyz"[d]) + " = " + fmt(L[d]) + " is too small for the minimum image (needs > " +
              fmt(need) + " = 2 (2 r_max + skin)); allowed: more particles or a different box.aspect");
  }

  if (s.observables.profiles) {
    // A slab thinner than a particle diameter is often empty: its local values are noise.
    const int bins = s.observables.profiles->bins;
    for (int d : {1, 2}) {
      if ((d == 1 && !s.observables.profiles->y) || (d == 2 && !s.observables.profiles->z)) continue;
      check(L[d] / bins >= 2.0 * s.min_radius(), "scene.observables.profiles.bins",
            "got " + std::to_string(bins) + ": slabs of L_" + std::string(1, "xyz"[d]) + " / bins = " + fmt(L[d] / bins) +
                " are thinner than the smallest particle diameter " + fmt(2.0 * s.min_radius()) +
                "; allowed: bins <= " + std::to_string(static_cast<int>(L[d] / (2.0 * s.min_radius()))));
    }
  }

  if (s.lubrication && s.lubrication->scheme == "explicit") {
    const double limit = explicit_lubrication_time_step_limit(s);
    check(s.run.dt < limit, "scene.run.dt",
          "got " + fmt(s.run.dt) + ", at or above the stability limit " + fmt(limit) +
              " of explicit lubrication (" +
              (s.lubrication->log_terms ? std::string("2 / the largest rate of the smallest pair's resistance with the log terms")
                                        : std::string("2 m_eff h_min / kappa for the smallest pair")) +
              "); allowed: dt < " + fmt(limit) +
              ", or lubrication.scheme \"implicit\"");
  }

  s.json = doc;
  return s;
}

void complete_scene_defaults(nlohmann::json& doc) {
  try {
    doc = load_scene(doc).json;
  } catch (const InputError&) {
    // Left as it is: whoever validates it names the problem.
  }
}

Scene load_scene_file(const std::string& path) { return load_scene(read_json_file(path, "scene file")); }

}  // namespace grains
