#include "campaign/cost_model.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <ostream>
#include <queue>

#include "campaign/campaign_spec.hpp"
#include "core/error.hpp"
#include "scene/scene.hpp"
#include "scene/schema_validator.hpp"
#include "simulation.hpp"

namespace grains::campaign {

namespace {

double interpolate(const std::vector<std::pair<double, double>>& table, double x) {
  if (table.empty()) return NAN;
  if (x <= table.front().first) return table.front().second;
  if (x >= table.back().first) return table.back().second;
  for (std::size_t k = 1; k < table.size(); ++k)
    if (x <= table[k].first) {
      const auto& [x0, y0] = table[k - 1];
      const auto& [x1, y1] = table[k];
      return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
    }
  return table.back().second;
}

double number(const nlohmann::json& scene, const std::string& path, double fallback) {
  const nlohmann::json* v = find_path(scene, path);
  return v && v->is_number() ? v->get<double>() : fallback;
}

nlohmann::json table_json(const std::vector<std::pair<double, double>>& t) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& [x, y] : t) a.push_back({x, y});
  return a;
}

std::vector<std::pair<double, double>> table_from(const nlohmann::json& a, const std::string& field) {
  std::vector<std::pair<double, double>> t;
  if (!a.is_array() || a.empty()) throw InputError("cost model: " + field + " must be a non-empty array of [phi, value]");
  for (const auto& e : a) {
    if (!e.is_array() || e.size() != 2 || !e[0].is_number() || !e[1].is_number())
      throw InputError("cost model: " + field + " entries must be [phi, value]");
    t.emplace_back(e[0].get<double>(), e[1].get<double>());
  }
  std::sort(t.begin(), t.end());
  return t;
}

double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// This process's CPU time: what a job costs, whatever else the machine runs (a descheduled
// process accumulates none), so a calibration on a busy machine still predicts CPU seconds.
double cpu_now() {
  timespec t{};
  ::clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The start-up strain of a fixed-normal-stress job with the relative controller: it typically
// settles within 0.1-0.3 strain (its cap is startup_max_strain).
constexpr double kTypicalStartupStrain = 0.2;

}  // namespace

CostModel CostModel::reference() {
  // Measured with `grains campaign calibrate` on the reference machine (this project's 2-core
  // x86-64 VM with AVX-512, one time-step study run beside it; docs/campaign.md "Cost plan"),
  // 2026-12-20, N = 2000, one thread.
  CostModel m;
  m.source = "reference";
  m.host = "reference machine (docs/campaign.md)";
  m.calibrated_utc = "2026-12-20";
  m.step_ns = {{0.50, 27.9}, {0.56, 47.9}, {0.60, 90.4}, {0.64, 103.8}};
  m.builds_per_strain = {{0.50, 52.5}, {0.56, 67.5}, {0.60, 107.5}, {0.64, 150.0}};
  m.build_ns = 747;
  m.sample_ns = 165;
  m.prepare_ns = 62.6;
  m.wet_factor = 3.93;
  m.two_thread_speedup = 1.0;  // measured 0.52 beside another run; 1.0 on a quiet machine (docs/performance.md)
  return m;
}

std::string CostModel::default_path() {
  if (const char* p = std::getenv("GRAINS_COST_MODEL"); p && *p) return p;
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x) return std::string(x) + "/grains/cost_model.json";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.config/grains/cost_model.json";
  return "";
}

CostModel CostModel::load(const std::string& path) {
  std::string p = path;
  if (p.empty()) {
    p = default_path();
    if (p.empty() || !std::filesystem::exists(p)) return reference();
  }
  return from_json(read_json_file(p, "cost model"), p);
}

nlohmann::json CostModel::to_json() const {
  return {{"host", host},
          {"calibrated_utc", calibrated_utc},
          {"calibration_particles", calibration_particles},
          {"step_ns", table_json(step_ns)},
          {"builds_per_strain", table_json(builds_per_strain)},
          {"build_ns", build_ns},
          {"sample_ns", sample_ns},
          {"prepare_ns", prepare_ns},
          {"wet_factor", wet_factor},
          {"two_thread_speedup", two_thread_speedup},
          {"what", "grains cost model (grains campaign calibrate): ns per particle and step of a dry one-thread step "
                   "against phi, neighbour builds per unit strain against phi, ns per particle of a build, a sample and "
                   "a preparation step, the wet/dry step ratio and the two-thread speed-up"}};
}

CostModel CostModel::from_json(const nlohmann::json& j, const std::string& source) {
  CostModel m;
  m.source = source;
  try {
    m.host = j.value("host", "");
    m.calibrated_utc = j.value("calibrated_utc", "");
    m.calibration_particles = j.value("calibration_particles", 2000);
    m.step_ns = table_from(j.at("step_ns"), "step_ns");
    m.builds_per_strain = table_from(j.at("builds_per_strain"), "builds_per_strain");
    m.build_ns = j.at("build_ns").get<double>();
    m.sample_ns = j.at("sample_ns").get<double>();
    m.prepare_ns = j.at("prepare_ns").get<double>();
    m.wet_factor = j.at("wet_factor").get<double>();
    m.two_thread_speedup = j.at("two_thread_speedup").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError("cost model " + source + ": " + e.what() + " (make one with grains campaign calibrate)");
  }
  return m;
}

namespace {
// The scene's protocol, or none when it cannot be read (the cost is then unknown).
std::optional<ProtocolSpec> readable_protocol(const nlohmann::json& scene) {
  const nlohmann::json* pr = find_path(scene, "protocol");
  if (!pr) return std::nullopt;
  try {
    return ProtocolSpec::read(*pr);
  } catch (const InputError&) {
    return std::nullopt;
  }
}
}  // namespace

std::optional<JobSteps> job_steps(const nlohmann::json& scene) {
  const double dt = number(scene, "run.dt", NAN);
  const std::optional<ProtocolSpec> protocol = readable_protocol(scene);
  const double rate = protocol ? protocol->shear_rate() : 0.0;
  if (!(dt > 0) || !(rate > 0)) return std::nullopt;
  JobSteps s;
  // Preparation steps (the engine's defaults when the scene has no preparation object).
  s.prepare = number(scene, "particles.preparation.grow_steps", 20000) + number(scene, "particles.preparation.relax_steps", 5000);
  s.strain = number(scene, "run.transient_strain", 0) + number(scene, "run.measure_strain", 0);
  if (const auto* p = protocol->get_if<FixedNormalStressSpec>()) {
    const double cap = p->startup_max_strain;
    // The paper's controller settles slower: half its cap, as the scheduler always assumed.
    s.strain += p->paper() ? 0.5 * cap : std::min(cap, kTypicalStartupStrain);
  }
  s.strain_per_step = rate * dt;
  s.run = s.strain / s.strain_per_step;
  s.samples = s.strain / number(scene, "run.sample_every_strain", 0.01);
  return s;
}

double estimated_phi(double sigma_yy, double inertial_number) {
  return std::clamp((0.5885 + 4.45 * sigma_yy) / (1.0 + 0.4 * inertial_number), 0.3, 0.66);
}

std::optional<JobCost> predict_cost(const CostModel& m, const nlohmann::json& scene) {
  const auto steps = job_steps(scene);
  const nlohmann::json* nj = find_path(scene, "particles.count");
  if (!steps || !nj || !nj->is_number()) return std::nullopt;
  const double n = nj->get<double>();
  JobCost c;
  c.steps = *steps;
  const ProtocolSpec protocol = *readable_protocol(scene);  // job_steps read it
  if (const auto* p = protocol.get_if<FixedNormalStressSpec>()) {
    c.phi = estimated_phi(p->sigma_yy, p->shear_rate / std::sqrt(p->sigma_yy));
  } else {
    c.phi = protocol.packing_phi();
  }
  double ns = interpolate(m.step_ns, c.phi) + m.build_ns * interpolate(m.builds_per_strain, c.phi) * steps->strain_per_step;
  if (find_path(scene, "lubrication")) ns *= m.wet_factor;
  const double threads = std::max(1.0, number(scene, "threads", 1));
  const double speedup = 1.0 + (m.two_thread_speedup - 1.0) * (threads - 1.0);
  c.ns_per_particle_step = ns * threads / speedup;
  c.cpu_seconds = 1e-9 * n * (steps->prepare * m.prepare_ns + steps->run * c.ns_per_particle_step + steps->samples * m.sample_ns);
  c.wall_seconds = c.cpu_seconds / threads;
  return c;
}

CostModel calibrate(int particles, std::ostream* progress) {
  CostModel m;
  m.step_ns.clear();
  m.builds_per_strain.clear();
  m.calibration_particles = particles;
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  m.host = host;
  {
    const std::time_t t = std::time(nullptr);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    m.calibrated_utc = buf;
  }
  const double rate = 1e-3;
  auto scene_at = [&](double phi, bool wet) {
    nlohmann::json j = {{"particles", {{"count", particles}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1}}},
                        {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
                        {"protocol", {{"type", "fixed_volume"}, {"phi", phi}, {"shear_rate", rate}}},
                        {"run", {{"transient_strain", 0.0}, {"measure_strain", 1.0}}}};
    if (wet) j["lubrication"] = {{"viscosity", 1.0}};
    return load_scene(j);
  };
  // CPU seconds (the cost), wall seconds (for the two-thread speed-up) and neighbour builds.
  struct Timed {
    double cpu, wall;
    long builds;
  };
  auto timed_steps = [](Simulation& sim, long steps) {
    const long b0 = sim.neighbors().builds();
    const double c0 = cpu_now(), t0 = now();
    for (long k = 0; k < steps; ++k) sim.step(false, false);
    return Timed{cpu_now() - c0, now() - t0, sim.neighbors().builds() - b0};
  };
  const double n = particles;
  double prepare_sum = 0, build_sum = 0, sample_sum = 0, dry58 = 0;
  int count = 0;
  for (double phi : {0.50, 0.56, 0.60, 0.64}) {
    const Scene s = scene_at(phi, false);
    Simulation sim(s);
    const double t0 = cpu_now();
    sim.prepare();
    prepare_sum += (cpu_now() - t0) / (n * (s.particles.grow_steps + s.particles.relax_steps));
    // Shear well into the flowing state first: a fresh packing costs less per step than a sheared one.
    const long warm = std::lround(0.3 / (rate * s.run.dt));
    timed_steps(sim, warm);
    const long steps = std::lround(0.4 / (rate * s.run.dt));
    const Timed one = timed_steps(sim, steps);
    const double seconds = one.cpu;
    const long builds = one.builds;
    const double tb0 = cpu_now();
    for (int k = 0; k < 3; ++k) sim.neighbors().build(sim.particles(), sim.box(), 1);
    const double build = (cpu_now() - tb0) / 3.0;
    const double ts0 = cpu_now();
    for (int k = 0; k < 10; ++k) (void)sim.sample();
    const double sample = (cpu_now() - ts0) / 10.0;
    const double step_ns = 1e9 * std::max(0.0, seconds - builds * build) / (steps * n);
    m.step_ns.emplace_back(phi, step_ns);
    m.builds_per_strain.emplace_back(phi, builds / (steps * rate * s.run.dt));
    build_sum += 1e9 * build / n;
    sample_sum += 1e9 * sample / n;
    ++count;
    if (phi == 0.56 || phi == 0.60) dry58 += 0.5 * step_ns;
    if (phi == 0.60 && ::sysconf(_SC_NPROCESSORS_ONLN) >= 2) {
      sim.set_threads(2);
      m.two_thread_speedup = one.wall / timed_steps(sim, steps).wall;
    }
    if (progress)
      *progress << "[calibrate] phi " << phi << ": " << step_ns << " ns per particle-step, " << builds << " builds in "
                << steps * rate * s.run.dt << " strain" << std::endl;
  }
  m.prepare_ns = 1e9 * prepare_sum / count;
  m.build_ns = build_sum / count;
  m.sample_ns = sample_sum / count;
  {
    const Scene s = scene_at(0.58, true);
    Simulation sim(s);
    sim.prepare();
    timed_steps(sim, std::lround(0.01 / (rate * s.run.dt)));
    const long steps = std::lround(0.05 / (rate * s.run.dt));
    m.wet_factor = 1e9 * timed_steps(sim, steps).cpu / (steps * n) / dry58;
    if (progress) *progress << "[calibrate] wet (eta = 1, phi 0.58): " << m.wet_factor << " x the dry step" << std::endl;
  }
  return m;
}

double scheduled_wall_seconds(std::vector<double> jobs, int slots) {
  std::sort(jobs.begin(), jobs.end(), std::greater<>());
  std::priority_queue<double, std::vector<double>, std::greater<>> load;
  for (int k = 0; k < std::max(1, slots); ++k) load.push(0.0);
  double end = 0;
  for (double w : jobs) {
    const double t = load.top() + w;
    load.pop();
    load.push(t);
    end = std::max(end, t);
  }
  return end;
}

}  // namespace grains::campaign
