#pragma once
// One realisation: the parts a scene names, assembled, and the time step that drives them.
// Step: kick(dt/2), box advance, drift, neighbour rebuild when the skin could be crossed,
// contact forces (with the stress only when someone asks; explicit lubrication here too),
// kick(dt/2), the protocol. Wet scenes with the implicit scheme follow the first half kick by
// a backward-Euler step of lubrication on the velocities over dt (or each half kick by one
// over dt/2: lubrication.implicit_solve).
#include <memory>

#include "forces/contact_forces.hpp"
#include "contact/hookean_contact.hpp"
#include "io/binary_io.hpp"
#include "lubrication/squeeze_lubrication.hpp"
#include "lubrication/tangential_lubrication.hpp"
#include "neighbor/neighbor_list.hpp"
#include "observables/contact_number.hpp"
#include "observables/energy_audit.hpp"
#include "observables/profiles.hpp"
#include "observables/stress.hpp"
#include "protocols/protocol.hpp"
#include "scene/scene.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

// Observables at one instant.
struct Sample {
  long step = 0;
  double time = 0, strain = 0;
  StressTensor contact, kinetic;
  StressTensor lubrication;  // wet scenes only
  // The paper's Sigma: the pair part, contact plus lubrication.
  StressTensor pair() const {
    StressTensor s = contact;
    s += lubrication;
    return s;
  }
  double phi = 0;
  ContactNumber z;
  KineticEnergy energy;
  double ly = 0, shear_rate = 0;
  double max_overlap_ratio = 0;  // deepest overlap / smaller radius at this step
  double cpu_seconds = 0;  // CPU time the run had spent when this sample was taken (runner)
};

class Simulation {
 public:
  // Overlaps beyond this fraction of the smaller radius stop the run with a diagnosis.
  static constexpr double kMaxOverlapRatio = 0.5;

  explicit Simulation(const Scene& scene);

  // Generates the packing, starts the shear from the affine profile and evaluates the
  // initial forces. Alternatively a checkpoint restores the state (see io/checkpoint).
  void prepare();
  // Starts the protocol and evaluates the forces of a configuration set by the caller
  // (particles and box already filled in: tests, imported states).
  void start_from_state();

  // One time step; with_stress: accumulate the pair stress this step (for a sample).
  // observed = false: the caller does not look at the particles before the next step (it only
  // steps on, or saves a checkpoint); then a dry fixed-volume step may apply the next step's
  // first half kick already (the same bits in the end; the velocities in between are the
  // leapfrog ones). The runner passes its sampling flag.
  void step(bool with_stress, bool observed = true);

  // Observables of the current state; the pair stress is that of the last step, which must
  // have been run with_stress (or be the initial evaluation).
  Sample sample();

  const Scene& scene() const { return scene_; }
  ParticleState& particles() { return particles_; }
  const ParticleState& particles() const { return particles_; }
  LeesEdwardsBox& box() { return box_; }
  const LeesEdwardsBox& box() const { return box_; }
  NeighborList& neighbors() { return neighbors_; }
  const NeighborList& neighbors() const { return neighbors_; }
  const HookeanContact& contact_law() const { return law_; }
  HookeanContact& contact_law() { return law_; }
  Protocol& protocol() { return *protocol_; }
  const Protocol& protocol() const { return *protocol_; }
  int threads() const { return threads_; }
  void set_threads(int t) { threads_ = t; }

  long step_count() const { return step_; }
  double time() const { return time_; }
  double strain() const { return strain_; }
  const ContactStepStats& last_contact_stats() const { return stats_; }
  bool wet() const { return lubrication_ != nullptr; }
  // Energy balance (scene observables.energy_balance): start the window now / report it.
  bool audited() const { return audit_ != nullptr; }
  void begin_energy_audit();
  nlohmann::json energy_audit_report() const;
  // Per-particle stresses (scene observables.profiles): asked for the next step, they come with
  // its contact forces; null unless the last step computed them.
  void request_particle_stress() { particle_stress_requested_ = true; }
  const std::vector<Tensor3>* particle_virial() const {
    return particle_stress_valid_ ? &particle_stress_->virial() : nullptr;
  }
  const LubricationStepStats& last_lubrication_stats() const { return lub_stats_; }
  // Benchmark only: at most max_iterations CG iterations per squeeze solve, converged or not
  // (the solver's cost floor, grains_bench time --cg-iterations). Throws for a dry scene.
  void cap_lubrication_iterations(int max_iterations);
  // Mean iterations per implicit solve since construction (0: none).
  double mean_lubrication_iterations() const {
    return lubrication_ && lubrication_->solves() > 0
               ? static_cast<double>(lubrication_->total_iterations()) / static_cast<double>(lubrication_->solves())
               : 0.0;
  }
  // The same for the tangential/rotational solve of the log-order terms (0: none).
  double mean_tangential_lubrication_iterations() const {
    return tangential_ && tangential_->solves() > 0
               ? static_cast<double>(tangential_->total_iterations()) / static_cast<double>(tangential_->solves())
               : 0.0;
  }
  double solid_volume() const { return solid_volume_; }

  // Everything the next step depends on, for checkpoints: a restored simulation continues
  // bit for bit (same particle order, neighbour list, springs, forces, controller state).
  void save_state(BinaryWriter& w) const;
  void load_state(BinaryReader& r);

 private:
  // The order of one velocity-Verlet step and its optional parts. What depends only on the
  // scene is decided once (plan_, in the constructor); what depends on the step (who looks at
  // it, what the protocol does) by step_flags() at its start. step() reads both, nothing else.
  struct StepPlan {
    bool lubrication = false;  // wet: kick, lubricate and drift are separate passes
    bool implicit = false;     // the lubrication is an implicit solve on the velocities
    bool solve_once = false;   // ... once per step, over dt, before the drift (a Lie split)
    bool fused_first_kick = false;  // dry: the first half kick in the drift's pass
    bool writeout_kick = false;     // the second half kick in the pair loop's write-out
  };
  struct StepFlags {
    bool protocol_stress = false;  // the protocol's update uses this step's pair stress
    bool protocol_acts = false;    // ... and may change the particles or the box
    bool stress = false;           // the pair loop accumulates the stress (asked, protocol, audit)
    bool ahead = false;            // the previous step's write-out applied this step's first half kick
    bool kick_ahead = false;       // this step's write-out applies the next step's first half kick
  };
  static StepPlan plan_for(const SqueezeLubrication* lubrication);
  StepFlags step_flags(bool with_stress, bool observed) const;

  void initialise();
  void configure_neighbors();
  // Implicit lubrication of the velocities over h; kicked: time the forces were kicked in since the last solve.
  void lubricate(double h, bool with_stress, double kicked);
  // Contact (and explicit lubrication) forces. kick != 0: a dry scene's half kick with them,
  // done in the contact loop's last pass when it can; returns whether it was.
  // kick_ahead: also the next step's first half kick, in the same pass.
  bool compute_forces(bool with_stress, double kick = 0, bool kick_ahead = false);
  [[noreturn]] void unstable(const std::string& cause) const;

  Scene scene_;
  int threads_;
  ParticleState particles_;
  LeesEdwardsBox box_;
  NeighborList neighbors_;
  HookeanContact law_;
  ContactForces contact_forces_;
  ContactCounter contact_counter_;
  std::unique_ptr<Protocol> protocol_;
  std::unique_ptr<SqueezeLubrication> lubrication_;  // null for a dry scene
  std::unique_ptr<TangentialLubrication> tangential_;  // null unless lubrication.log_terms
  std::unique_ptr<EnergyAudit> audit_;               // null unless the scene asks
  std::unique_ptr<ParticleStress> particle_stress_;  // null unless the scene asks for profiles
  bool particle_stress_requested_ = false, particle_stress_valid_ = false;
  ContactStepStats stats_;
  LubricationStepStats lub_stats_;
  LubricationStepStats tangential_stats_;  // the log-order solve's share, folded into lub_stats_
  bool stress_valid_ = false;
  bool kicked_ahead_ = false;  // the velocities already carry the next step's first half kick
  StepPlan plan_;
  long step_ = 0;
  double time_ = 0, strain_ = 0;
  double solid_volume_ = 0;
};

}  // namespace grains
