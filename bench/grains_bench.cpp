// grains_bench: times the engine's time stepping alone, from a prepared sheared state, the way
// LAMMPS's in.timing does from its restart (see bench/README.md and docs/performance.md).
//
//   grains_bench prepare SCENE STATE [--strain S] [--threads T]
//       packing + shear up to strain S (default 0.5) from the affine start, then saves the state.
//   grains_bench time SCENE STATE [--steps N] [--threads T] [--repeats R] [--sample-every K]
//       loads the state, rebuilds the neighbour list (with the scene's skin), then times N steps
//       (default 20000) of Simulation::step exactly as `grains run` drives them: the stress is
//       accumulated and a full sample (stress, kinetic stress, z, energy) taken every K steps
//       (default: every 0.01 strain, as a run samples). One JSON line per repeat.
//       --cg-iterations M (wet scenes): at most M conjugate-gradient iterations per squeeze solve,
//       converged or not — a measurement of the solver's cost floor, not a way to run (M >= 1).
//   grains_bench collision SCENE [--dt DT] [--vn V] [--vt W] [--phases K]
//       binary collisions per radius pair of the scene (small-small, small-large, large-large)
//       at impact speed V (default 0.01) and tangential slip W (default V/5), at the scene's dt
//       or DT, with K (default 16) initial gaps spread over one step of approach (the phase of
//       the contact's start within a step): the mean, smallest and largest e_n and e_t, and the
//       contact steps, one JSON line per pair (the time-step study, scripts/timestep_study.py).
//   grains_bench breakdown SCENE STATE [--steps N] [--threads T]
//       the cost of each part of a step measured alone on the loaded state: pair forces (with
//       the stress, with the second half kick), neighbour build (and how often the run
//       rebuilds), integration, a sample.
//
// GRAINS_SIMD=scalar|avx512 in the environment picks the pair loop and integrator (core/simd.hpp).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "forces/contact_forces.hpp"
#include "core/error.hpp"
#include "integrate/velocity_verlet.hpp"
#include "io/checkpoint.hpp"
#include "observables/binary_collision.hpp"
#include "scene/scene.hpp"
#include "simulation.hpp"

using namespace grains;

namespace {

double now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

long max_rss_kb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

struct Args {
  std::string command, scene, state;
  double strain = 0.5;
  long steps = 20000;
  int threads = 1, repeats = 1;
  long sample_every = 0;
  int cg_iterations = 0;  // > 0: cap on the squeeze solve's CG iterations
  double dt = 0, vn = 0.01, vt = -1;  // collision
  int phases = 16;
};

Args parse(int argc, char** argv) {
  if (argc < 3 || (argc < 4 && std::string(argv[1]) != "collision"))
    throw InputError("usage: grains_bench prepare|time|breakdown SCENE STATE [options], grains_bench collision SCENE [options]");
  Args a;
  a.command = argv[1];
  a.scene = argv[2];
  const int first = a.command == "collision" ? 3 : 4;
  if (first == 4) a.state = argv[3];
  for (int k = first; k < argc; ++k) {
    const std::string o = argv[k];
    if (k + 1 >= argc) throw InputError("option " + o + " needs a value");
    const char* v = argv[++k];
    if (o == "--strain") a.strain = std::atof(v);
    else if (o == "--steps") a.steps = std::atol(v);
    else if (o == "--threads") a.threads = std::atoi(v);
    else if (o == "--repeats") a.repeats = std::atoi(v);
    else if (o == "--sample-every") a.sample_every = std::atol(v);
    else if (o == "--dt") a.dt = std::atof(v);
    else if (o == "--vn") a.vn = std::atof(v);
    else if (o == "--vt") a.vt = std::atof(v);
    else if (o == "--phases") a.phases = std::max(1, std::atoi(v));
    else if (o == "--cg-iterations") {
      a.cg_iterations = std::atoi(v);
      if (a.cg_iterations < 1) throw InputError("--cg-iterations: got " + std::string(v) + "; allowed: an integer >= 1");
    }
    else throw InputError("unknown option " + o);
  }
  return a;
}

CheckpointHeader header(const Scene& s) { return {"grains_bench", s.json.dump()}; }

void load(Simulation& sim, const Scene& s, const std::string& path) {
  const std::string payload = read_checkpoint(path, header(s));
  BinaryReader r(payload.data(), payload.size());
  sim.load_state(r);
}

int prepare(const Args& a, const Scene& s) {
  Simulation sim(s);
  sim.set_threads(a.threads);
  const double t0 = now();
  sim.prepare();
  const double t1 = now();
  const double dstrain = s.protocol.shear_rate() * s.run.dt;
  const long steps = dstrain > 0 ? std::lround(a.strain / dstrain) : 0;
  for (long k = 0; k < steps; ++k) sim.step(false, false);
  sim.step(true);  // the saved state carries a stress
  BinaryWriter w;
  sim.save_state(w);
  write_checkpoint(a.state, header(s), w.bytes());
  std::printf("{\"n\": %zu, \"prepare_seconds\": %.3f, \"shear_steps\": %ld, \"shear_seconds\": %.3f}\n",
              sim.particles().size(), t1 - t0, steps + 1, now() - t1);
  return 0;
}

int time_steps(const Args& a, const Scene& s) {
  const double dstrain = s.protocol.shear_rate() * s.run.dt;
  const long every = a.sample_every > 0 ? a.sample_every
                                        : std::max(1L, std::lround(s.run.sample_every_strain / std::max(dstrain, 1e-300)));
  for (int rep = 0; rep < a.repeats; ++rep) {
    Simulation sim(s);
    sim.set_threads(a.threads);
    load(sim, s, a.state);
    if (a.cg_iterations > 0) sim.cap_lubrication_iterations(a.cg_iterations);
    sim.neighbors().build(sim.particles(), sim.box(), a.threads);
    const long builds0 = sim.neighbors().builds();
    const ContactForces probe;
    double sxy = 0;
    const double t0 = now();
    for (long k = 1; k <= a.steps; ++k) {
      const bool sample = k % every == 0;
      sim.step(sample, sample);  // as the runner: the state is looked at on sampled steps only
      if (sample) sxy += sim.sample().contact.xy();
    }
    const double dt = now() - t0;
    const double n = static_cast<double>(sim.particles().size());
    const Sample last = sim.sample();
    std::printf(
        "{\"n\": %.0f, \"threads\": %d, \"kernel\": \"%s\", \"steps\": %ld, \"seconds\": %.4f, "
        "\"steps_per_second\": %.2f, \"ns_per_particle_step\": %.3f, \"particle_steps_per_second_per_core\": %.4g, "
        "\"pairs_per_particle\": %.3f, \"z\": %.3f, \"neighbor_builds\": %ld, \"steps_per_build\": %.1f, "
        "\"samples\": %ld, \"sigma_xy\": %.6g, \"cg_iterations_per_solve\": %.2f, \"max_rss_kb\": %ld, "
        "\"rss_bytes_per_particle\": %.1f}\n",
        n, a.threads, ContactForces::kernel_name(probe.kernel()), a.steps, dt, a.steps / dt, 1e9 * dt / (a.steps * n),
        a.steps * n / dt / a.threads, sim.neighbors().size() / n, last.z.z, sim.neighbors().builds() - builds0,
        static_cast<double>(a.steps) / std::max(1L, sim.neighbors().builds() - builds0), a.steps / every, sxy,
        sim.mean_lubrication_iterations(), max_rss_kb(), 1024.0 * max_rss_kb() / n);
    std::fflush(stdout);
  }
  return 0;
}

// Each part alone on copies of the loaded state; times per step in microseconds.
int breakdown(const Args& a, const Scene& s) {
  Simulation sim(s);
  sim.set_threads(a.threads);
  load(sim, s, a.state);
  sim.neighbors().build(sim.particles(), sim.box(), a.threads);
  const double n = static_cast<double>(sim.particles().size());
  const long reps = std::max(10L, a.steps / 10);
  const double dt = s.run.dt;

  // How often the real run rebuilds.
  Simulation run_copy(s);
  run_copy.set_threads(a.threads);
  load(run_copy, s, a.state);
  run_copy.neighbors().build(run_copy.particles(), run_copy.box(), a.threads);
  const long b0 = run_copy.neighbors().builds();
  const double r0 = now();
  for (long k = 0; k < a.steps; ++k) run_copy.step(false, false);
  const double step_us = 1e6 * (now() - r0) / a.steps;
  const double builds_per_step = static_cast<double>(run_copy.neighbors().builds() - b0) / a.steps;

  ParticleState p = sim.particles();
  LeesEdwardsBox box = sim.box();
  NeighborList list = sim.neighbors();
  ContactForces forces;
  ContactStepStats stats;
  auto timed = [&](auto&& f, long count) {
    f();  // warm
    const double t0 = now();
    for (long k = 0; k < count; ++k) f();
    return 1e6 * (now() - t0) / count;
  };
  const double pair_us = timed([&] { forces.compute(p, box, list, sim.contact_law(), dt, a.threads, false, stats); }, reps);
  const double pair_stress_us =
      timed([&] { forces.compute(p, box, list, sim.contact_law(), dt, a.threads, true, stats); }, reps);
  // The contact loop with the second half kick in its last pass, as dry steps run it (the kick
  // alternates in sign so that the velocities stay where they are).
  double sign = 1;
  const double pair_kick_us = timed(
      [&] {
        forces.compute(p, box, list, sim.contact_law(), dt, a.threads, false, stats, HalfKicks{sign * 0.5 * dt, 1});
        sign = -sign;
      },
      reps);
  ParticleState pb = p;
  NeighborList lb = list;
  const double build_us = timed([&] { lb.build(pb, box, a.threads); }, std::max(5L, reps / 20));
  // Integration: the fused first half kick + drift, and the second half kick, with zero forces
  // so that the state does not run away (the cost does not depend on the values).
  ParticleState pi = p;
  for (Vec3& f : pi.force) f = Vec3{};
  for (Vec3& t : pi.torque) t = Vec3{};
  const double integrate_us = timed(
      [&] {
        kick_drift(pi, box, 0.5 * dt, dt, a.threads);
        kick(pi, 0.5 * dt, a.threads);
      },
      reps);
  const double integrate_kick_drift_us = timed([&] { kick_drift(pi, box, 0.5 * dt, dt, a.threads); }, reps);
  const double integrate_unfused_us = timed(
      [&] {
        kick(pi, 0.5 * dt, a.threads);
        drift(pi, box, dt, a.threads);
        kick(pi, 0.5 * dt, a.threads);
      },
      reps);
  const double sample_us = timed([&] { (void)sim.sample(); }, std::max(5L, reps / 20));
  const double every = std::max(1.0, s.run.sample_every_strain / (s.protocol.shear_rate() * dt));
  std::printf(
      "{\"n\": %.0f, \"threads\": %d, \"kernel\": \"%s\", \"pairs\": %zu, \"step_us\": %.2f, \"pair_forces_us\": %.2f, "
      "\"pair_forces_with_stress_us\": %.2f, \"pair_forces_with_kick_us\": %.2f, \"neighbor_build_us\": %.1f, \"builds_per_step\": %.5f, "
      "\"neighbor_build_per_step_us\": %.2f, \"integration_us\": %.2f, \"kick_drift_us\": %.2f, "
      "\"integration_unfused_us\": %.2f, "
      "\"sample_us\": %.1f, "
      "\"sample_per_step_us\": %.3f, \"sample_every_steps\": %.0f}\n",
      n, a.threads, ContactForces::kernel_name(forces.kernel()), list.size(), step_us, pair_us, pair_stress_us,
      pair_kick_us, build_us, builds_per_step, build_us * builds_per_step, integrate_us, integrate_kick_drift_us, integrate_unfused_us, sample_us,
      sample_us / every, every);
  return 0;
}

}  // namespace

int collision(const Args& a, Scene s) {
  if (a.dt > 0) s.run.dt = a.dt;
  if (!(a.vn > 0)) throw InputError("--vn: got " + std::to_string(a.vn) + "; allowed: > 0");
  const double vt = a.vt >= 0 ? a.vt : 0.2 * a.vn;
  const TimeStepLimits lim = contact_time_step_limits(s);
  std::vector<double> radii = s.particles.radii;
  std::sort(radii.begin(), radii.end());
  for (std::size_t i = 0; i < radii.size(); ++i)
    for (std::size_t j = i; j < radii.size(); ++j) {
      double en = 0, et = 0, en_lo = 1e300, en_hi = -1e300, et_lo = 1e300, et_hi = -1e300, steps = 0;
      for (int k = 0; k < a.phases; ++k) {
        const double gap = 0.001 + (k + 0.5) / a.phases * a.vn * s.run.dt;
        const CollisionResult r = binary_collision(s, radii[i], radii[j], a.vn, vt, gap);
        en += r.e_n / a.phases;
        et += r.e_t / a.phases;
        steps += static_cast<double>(r.contact_steps) / a.phases;
        en_lo = std::min(en_lo, r.e_n);
        en_hi = std::max(en_hi, r.e_n);
        et_lo = std::min(et_lo, r.e_t);
        et_hi = std::max(et_hi, r.e_t);
      }
      std::printf("{\"dt\": %.6g, \"contact_time_over_dt\": %.3f, \"ri\": %g, \"rj\": %g, \"vn\": %g, \"vt\": %g, "
                  "\"phases\": %d, \"e_n\": %.6f, \"e_n_min\": %.6f, \"e_n_max\": %.6f, \"e_t\": %.6f, "
                  "\"e_t_min\": %.6f, \"e_t_max\": %.6f, \"contact_steps\": %.2f}\n",
                  s.run.dt, lim.contact_time / s.run.dt, radii[i], radii[j], a.vn, vt, a.phases, en, en_lo, en_hi, et,
                  et_lo, et_hi, steps);
    }
  return 0;
}

int main(int argc, char** argv) {
  try {
    const Args a = parse(argc, argv);
    Scene s = load_scene_file(a.scene);
    if (a.cg_iterations > 0 && !s.lubrication) throw InputError("--cg-iterations: the scene has no lubrication");
    if (a.command == "prepare") return prepare(a, s);
    if (a.command == "time") return time_steps(a, s);
    if (a.command == "breakdown") return breakdown(a, s);
    if (a.command == "collision") return collision(a, s);
    throw InputError("unknown command " + a.command + " (prepare, time, breakdown, collision)");
  } catch (const std::exception& e) {
    std::cerr << "grains_bench: " << e.what() << "\n";
    return 2;
  }
}
