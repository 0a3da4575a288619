#include "simulation.hpp"

#include <optional>

#include "forces/observed_pair_loop.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "core/error.hpp"
#include "io/binary_io.hpp"
#include "integrate/velocity_verlet.hpp"
#include "prepare/packing.hpp"

namespace grains {

Simulation::Simulation(const Scene& scene)
    : scene_(scene),
      threads_(scene.threads),
      law_(HookeanContact::make(scene.contact.stiffness, scene.contact.friction, scene.contact.restitution,
                                scene.contact.tangential_stiffness_ratio, scene.contact.tangential_damping_ratio)),
      protocol_(make_protocol(scene)) {
  if (scene.lubrication) {
    LubricationParams lp;
    lp.viscosity = scene.lubrication->viscosity;
    lp.h_min = scene.lubrication->h_min;
    lp.h_max = scene.lubrication->h_max;
    lp.scheme = scene.lubrication->scheme == "implicit" ? LubricationParams::Scheme::Implicit
                                                        : LubricationParams::Scheme::Explicit;
    lp.split = scene.lubrication->implicit_solve == "each_half_kick" ? LubricationParams::Split::EachHalfKick
                                                                      : LubricationParams::Split::OncePerStep;
    lp.preconditioner = scene.lubrication->preconditioner == "gauss_seidel"
                            ? LubricationParams::Preconditioner::SymmetricGaussSeidel
                            : LubricationParams::Preconditioner::BlockJacobi;
    lp.tolerance = scene.lubrication->tolerance;
    lp.stokes_drag = scene.lubrication->stokes_drag;
    lp.log_terms = scene.lubrication->log_terms;
    lubrication_ = std::make_unique<SqueezeLubrication>(lp);
    if (lp.log_terms) tangential_ = std::make_unique<TangentialLubrication>(lp);
  }
  if (scene.observables.energy_balance) audit_ = std::make_unique<EnergyAudit>();
  if (scene.observables.profiles) particle_stress_ = std::make_unique<ParticleStress>();
  plan_ = plan_for(lubrication_.get());
  configure_neighbors();
}

Simulation::StepPlan Simulation::plan_for(const SqueezeLubrication* lubrication) {
  // Velocity Verlet. Wet scenes with the implicit scheme put the lubrication on the velocities
  // by backward Euler, (M + h R) v' = M v + h b, right before the drift, so the drift moves with
  // the lubricated velocity (exact for the overdamped balance R v = F):
  //  - once per step (default, a Lie split): after the first half kick, over the whole dt. The
  //    velocities since the last solve have received both half kicks of F(x_n), so the drift
  //    velocity solves (M + dt R) v = M v_prev + dt F + dt b, as the per-half-kick form does in
  //    two halves. The lubrication stress of the step is that of this solve (at x_n).
  //  - each half kick: after each half kick over dt/2 (twice the work; the stress is that of
  //    the second solve, at x_{n+1}).
  // Dry scenes do the first half kick in the drift's pass (kick_drift: the same bits, one pass).
  // The second half kick (and, when nobody looks in between, the next step's first) goes in the
  // contact loop's write-out: dry scenes, and wet ones solved once per step (the solve works on
  // the kicked velocities whoever kicked them; explicit lubrication adds to p.force after the
  // contact loop, and one solve per half kick sits between the kick and the next step).
  StepPlan p;
  p.lubrication = lubrication != nullptr;
  p.implicit = lubrication && lubrication->params().scheme == LubricationParams::Scheme::Implicit;
  p.solve_once = p.implicit && lubrication->params().split == LubricationParams::Split::OncePerStep;
  p.fused_first_kick = !lubrication;
  p.writeout_kick = !lubrication || p.solve_once;
  return p;
}

Simulation::StepFlags Simulation::step_flags(bool with_stress, bool observed) const {
  StepFlags f;
  f.protocol_stress = protocol_->needs_stress_this_step();
  f.protocol_acts = protocol_->changes_state_this_step();
  f.stress = with_stress || f.protocol_stress || audit_;
  f.ahead = kicked_ahead_;
  // The next step's first half kick can join this step's write-out (the same operations as in
  // its own pass: the same bits) when nobody looks at the velocities in between: no sample, no
  // stress, no audit, no particle stress, and a protocol that changes nothing after the forces.
  f.kick_ahead = !observed && !f.stress && !audit_ && !particle_stress_requested_ && !f.protocol_acts;
  return f;
}

void Simulation::cap_lubrication_iterations(int max_iterations) {
  if (!lubrication_) throw InputError("the scene has no lubrication to cap the solver of");
  if (max_iterations < 1) throw InputError("a CG iteration cap must be >= 1");
  lubrication_->set_max_iterations(max_iterations);
}

void Simulation::begin_energy_audit() {
  if (audit_) audit_->begin(EnergyAudit::energy(particles_, box_, neighbors_, law_));
}

nlohmann::json Simulation::energy_audit_report() const {
  return audit_ ? audit_->report(EnergyAudit::energy(particles_, box_, neighbors_, law_)) : nlohmann::json();
}

void Simulation::configure_neighbors() {
  neighbors_.skin = scene_.run.skin;
  neighbors_.reach = lubrication_ ? lubrication_->params().h_max : 0.0;
}

void Simulation::prepare() {
  generate_packing(scene_, particles_, box_, threads_);
  // Shear starts from the affine profile v = (shear_rate * y, 0, 0), spins at rest.
  protocol_->start(box_);
  for (Body& b : particles_.body) {
    b.vx = box_.shear_rate * b.y;
    b.vy = b.vz = 0;
    b.wx = b.wy = b.wz = 0;
  }
  neighbors_ = NeighborList{};
  configure_neighbors();
  initialise();
}

void Simulation::start_from_state() {
  protocol_->start(box_);
  initialise();
}

void Simulation::initialise() {
  solid_volume_ = particles_.solid_volume();
  neighbors_.build(particles_, box_, threads_);
  compute_forces(true);
}

bool Simulation::compute_forces(bool with_stress, double kick, bool kick_ahead) {
  bool kicked = false;
  const bool split_stress = particle_stress_requested_ && particle_stress_;
  if (audit_ || split_stress) {
    // An observed step: the same forces from the scalar loop, which hands every pair to the
    // energy audit and/or the per-particle stress of a profile step, in one walk.
    std::optional<EnergyAudit::Observer> dissipation;
    std::optional<ParticleStress::Observer> split;
    if (audit_) dissipation.emplace(audit_->observer(particles_, neighbors_, law_, scene_.run.dt));
    if (split_stress) split.emplace(particle_stress_->observer(particles_.size()));
    ObserverSet<EnergyAudit::Observer, ParticleStress::Observer> observers{
        {dissipation ? &*dissipation : nullptr, split ? &*split : nullptr}};
    observed_pair_loop(particles_, box_, neighbors_, law_, scene_.run.dt, stats_, observers);
    if (dissipation) audit_->add(*dissipation);
    with_stress = true;
  } else {
    // With several threads the fused write-out is slower than a separate kick pass (measured:
    // N = 2000, 2 threads, 70 against 41 + 3 us), so it is a one-thread optimisation. The caller
    // asks for it only where the contact forces are all the kick applies (dry scenes, and wet
    // ones whose lubrication is a once-per-step implicit solve: not in p.force).
    kicked = kick != 0 && threads_ == 1;
    kicked_ahead_ = kicked && kick_ahead;
    // Wet scenes: the contact loop's screen also lists the pairs in lubrication range for the
    // next collection (the same pairs and values as the lubrication's own screen; one pass over
    // the list less), valid until positions or the box change (invalidate_geometry).
    lub::ScreenOutput* near = lubrication_ ? lubrication_->near_pairs(neighbors_.size()) : nullptr;
    if (contact_forces_.compute(particles_, box_, neighbors_, law_, scene_.run.dt, threads_, with_stress, stats_,
                                HalfKicks{kick, kicked ? (kicked_ahead_ ? 2 : 1) : 0}, near,
                                lubrication_ ? lubrication_->params().h_max : 0.0))
      lubrication_->near_pairs_listed(neighbors_.generation());
  }
  if (lubrication_ && lubrication_->params().scheme == LubricationParams::Scheme::Explicit) {
    lubrication_->add_forces(particles_, box_, neighbors_, with_stress, lub_stats_);
    if (tangential_) tangential_->add_forces(particles_, box_, neighbors_, with_stress, lub_stats_);
    if (audit_) audit_->add_lubrication_dissipation(lub_stats_.dissipation * scene_.run.dt);
  }
  stress_valid_ = with_stress;
  particle_stress_valid_ = split_stress;
  particle_stress_requested_ = false;
  if (!(stats_.max_overlap_ratio <= kMaxOverlapRatio)) {
    std::ostringstream s;
    s << "overlap beyond " << kMaxOverlapRatio << " of the smaller radius";
    unstable(s.str());
  }
  return kicked;
}

void Simulation::unstable(const std::string& cause) const {
  std::ostringstream s;
  s << "run stopped at step " << step_ << " (strain " << strain_ << "): " << cause << ".";
  const TimeStepLimits lim = contact_time_step_limits(scene_);
  if (stats_.worst_i >= 0) {
    const Body& a = particles_.body[stats_.worst_i];
    const Body& b = particles_.body[stats_.worst_j];
    double dvx;
    const Vec3 d = box_.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    Vec3 v{a.vx - b.vx + dvx, a.vy - b.vy, a.vz - b.vz};
    const double dist = norm(d);
    const double vn = dist > 0 ? dot(v, d) / dist : 0.0;
    const double meff = a.mass * b.mass / (a.mass + b.mass);
    const double tc = std::numbers::pi * std::sqrt(meff / law_.kn);
    s << " Worst pair: particles " << particles_.id[stats_.worst_i] << " and " << particles_.id[stats_.worst_j]
      << " (radii " << a.radius << ", " << b.radius << "), overlap " << stats_.worst_overlap << " = "
      << stats_.max_overlap_ratio << " of the smaller radius, normal relative speed " << vn << ".";
    s << " Its contact time is " << tc << "; a safe time step is <= " << tc / kStepsPerContact << " (scene dt " << scene_.run.dt
      << ", stability limit of the stiffest pair " << lim.critical << ").";
    s << " If dt is already safe, the load is too large for the stiffness: overlaps scale as stress/k.";
  } else {
    s << " A safe time step for the stiffest contact is <= " << lim.recommended << " (scene dt " << scene_.run.dt << ").";
  }
  throw InstabilityError(s.str());
}

void Simulation::lubricate(double h, bool with_stress, double kicked) {
  if (!lubrication_) return;
  switch (lubrication_->params().scheme) {
    case LubricationParams::Scheme::Implicit:
      // The log-order tangential/rotational terms first (a Lie split of two backward-Euler
      // solves): the stiff squeeze solve last, so that the drift moves with velocities in its
      // balance (the other order lets the tangential solve's change of the normal relative
      // velocities through undamped for one drift).
      if (tangential_) {
        tangential_stats_ = LubricationStepStats{};
        tangential_->implicit_update(particles_, box_, neighbors_, h, with_stress, tangential_stats_);
      }
      lubrication_->implicit_update(particles_, box_, neighbors_, h, with_stress, lub_stats_, kicked);
      if (tangential_) {
        for (int c = 0; c < 9; ++c) lub_stats_.virial[c] += tangential_stats_.virial[c];
        lub_stats_.dissipation += tangential_stats_.dissipation;
      }
      break;
    case LubricationParams::Scheme::Explicit:
      return;  // part of compute_forces
  }
  if (audit_) audit_->add_lubrication_dissipation(lub_stats_.dissipation);
}

void Simulation::step(bool with_stress, bool observed) {
  const double dt = scene_.run.dt;
  const StepPlan& plan = plan_;
  const StepFlags f = step_flags(with_stress, observed);
  kicked_ahead_ = false;
  const std::int32_t* rows = contact_forces_.thread_rows(particles_.size(), threads_);
  // 1. First half kick (unless the last write-out did it) and the lubrication before the drift.
  if (!plan.fused_first_kick) {
    if (!f.ahead) kick(particles_, 0.5 * dt, threads_, default_simd_path(), rows);
    if (plan.solve_once)
      lubricate(dt, f.stress, dt);
    else
      lubricate(0.5 * dt, audit_ != nullptr, 0.5 * dt);
  }
  // 2. Drift (with the first half kick in its pass for dry scenes), the box, the neighbour list.
  box_.advance(dt);
  neighbors_.add_strain(box_.shear_rate * dt);
  const DriftResult dr = plan.fused_first_kick && !f.ahead
                             ? kick_drift(particles_, box_, 0.5 * dt, dt, threads_, default_simd_path(), rows)
                             : drift(particles_, box_, dt, threads_, default_simd_path(), rows);
  ++step_;
  time_ += dt;
  strain_ += box_.shear_rate * dt;
  if (lubrication_) lubrication_->invalidate_geometry();
  if (!dr.finite) unstable("a position or velocity is no longer finite");
  if (neighbors_.needs_rebuild(dr.max_displacement, box_)) neighbors_.build(particles_, box_, threads_);
  // 3. Forces, with the second half kick (and the next step's first, f.kick_ahead) in the pair
  //    loop's write-out where the plan allows; else the second half kick in its own pass.
  if (!compute_forces(f.stress, plan.writeout_kick ? 0.5 * dt : 0.0, f.kick_ahead))
    kick(particles_, 0.5 * dt, threads_, default_simd_path(), contact_forces_.thread_rows(particles_.size(), threads_));
  if (plan.implicit && !plan.solve_once) lubricate(0.5 * dt, f.stress, 0.5 * dt);
  // 4. The step's virial, the energy audit, and the protocol's update.
  Tensor3 virial = stats_.virial;
  if (lubrication_)
    for (int c = 0; c < 9; ++c) virial[c] += lub_stats_.virial[c];
  if (audit_) audit_->add_boundary_work(particles_, box_, virial, dt);
  const double ly_before = box_.ly, rate_before = box_.shear_rate;
  if (f.protocol_stress) {
    const StressTensor s = pair_stress(virial, box_.volume());
    protocol_->update(particles_, box_, &s, dt);
  } else {
    protocol_->update(particles_, box_, nullptr, dt);
  }
  if (audit_) audit_->add_volume_work(box_.ly / ly_before, virial, particles_, box_);
  if (lubrication_ && (box_.ly != ly_before || box_.shear_rate != rate_before)) lubrication_->invalidate_geometry();
}

void Simulation::save_state(BinaryWriter& w) const {
  w.put(step_);
  w.put(time_);
  w.put(strain_);
  w.put(solid_volume_);
  w.put(box_);
  w.put_vector(particles_.body);
  w.put_vector(particles_.force);
  w.put_vector(particles_.torque);
  w.put_vector(particles_.displacement);
  w.put_vector(particles_.id);
  w.put_vector(particles_.species);
  w.put_vector(neighbors_.pair_i);
  w.put_vector(neighbors_.pair_j);
  w.put_vector(neighbors_.history);
  w.put(neighbors_.build_state());
  w.put(neighbors_.max_radius());
  w.put(stats_.virial);
  w.put(stats_.contacts);
  w.put(stats_.max_overlap_ratio);
  w.put(stress_valid_);
  w.put(kicked_ahead_);
  w.put(lub_stats_);
  w.put(audit_ ? audit_->totals() : EnergyAudit::Totals{});
  w.put_string(protocol_->state().dump());
  if (lubrication_) {
    // Only a warm start made for the current particle order is carried over.
    const bool current = lubrication_->warm_start_generation() == neighbors_.generation();
    w.put(current);
    w.put_vector(lubrication_->warm_start_state());
  }
}

void Simulation::load_state(BinaryReader& r) {
  step_ = r.get<long>();
  time_ = r.get<double>();
  strain_ = r.get<double>();
  solid_volume_ = r.get<double>();
  box_ = r.get<LeesEdwardsBox>();
  r.get_vector(particles_.body);
  r.get_vector(particles_.force);
  r.get_vector(particles_.torque);
  r.get_vector(particles_.displacement);
  r.get_vector(particles_.id);
  r.get_vector(particles_.species);
  const std::size_t n = particles_.body.size();
  if (particles_.force.size() != n || particles_.id.size() != n || n != static_cast<std::size_t>(scene_.particles.count))
    throw CheckpointError("inconsistent particle arrays");
  r.get_vector(neighbors_.pair_i);
  r.get_vector(neighbors_.pair_j);
  r.get_vector(neighbors_.history);
  const auto bs = r.get<NeighborList::BuildState>();
  const double rmax = r.get<double>();
  neighbors_.restore(bs, rmax);
  stats_ = ContactStepStats{};
  stats_.virial = r.get<Tensor3>();
  stats_.contacts = r.get<long>();
  stats_.max_overlap_ratio = r.get<double>();
  stress_valid_ = r.get<bool>();
  kicked_ahead_ = r.get<bool>();
  lub_stats_ = r.get<LubricationStepStats>();
  const auto totals = r.get<EnergyAudit::Totals>();
  if (audit_) audit_->restore(totals);
  protocol_->restore(nlohmann::json::parse(r.get_string()));
  if (lubrication_) {
    const bool current = r.get<bool>();
    std::vector<double> dv;
    r.get_vector(dv);
    lubrication_->restore_warm_start(std::move(dv), current ? neighbors_.generation() : 0);
  }
}

Sample Simulation::sample() {
  Sample s;
  s.step = step_;
  s.time = time_;
  s.strain = strain_;
  s.contact = stress_valid_ ? pair_stress(stats_.virial, box_.volume()) : StressTensor{};
  if (lubrication_ && stress_valid_) s.lubrication = pair_stress(lub_stats_.virial, box_.volume());
  s.kinetic = kinetic_stress(particles_, box_, threads_);
  s.phi = solid_volume_ / box_.volume();
  s.z = contact_counter_.measure(particles_, box_, neighbors_);
  s.energy = kinetic_energy(particles_, box_);
  s.ly = box_.ly;
  s.shear_rate = box_.shear_rate;
  s.max_overlap_ratio = stats_.max_overlap_ratio;
  return s;
}

}  // namespace grains
