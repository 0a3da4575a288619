#pragma once
// Energy balance of a run, for the stability suite: over a window,
//   work done by the boundaries = dissipation + change of (kinetic + elastic) energy.
// Boundary power: gdot V (sigma^pair_yx + sigma^kin_xy) for the Lees-Edwards shear (the
// affine flow does work on the pair forces through y_ij F_ij,x) plus sigma_yy dV/V ... for a
// moving L_y; dissipation: eta_n v_n^2 of the normal dashpots, and for the tangential
// springs -F_t.v_t minus the change of their stored energy (which counts the dashpots and the
// Coulomb slip), plus kappa/h w^2 of the lubrication. Elastic energy: k delta^2 / 2 +
// k_t |xi|^2 / 2. Enabled by the scene (observables.energy_balance); then the contact forces
// come from this scalar loop over the same kernel, with the per-pair bookkeeping, and the
// stress is evaluated every step. A scene that does not ask pays nothing.
#include <nlohmann/json.hpp>

#include "forces/contact_forces.hpp"
#include "contact/hookean_contact.hpp"
#include "neighbor/neighbor_list.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

class EnergyAudit {
 public:
  // This step's normal-damping and tangential dissipation, pair by pair, as an observer of the
  // observed pair loop (forces/observed_pair_loop.hpp); add() puts it into the running totals.
  struct Observer {
    const ParticleState& p;
    const NeighborList& list;
    const HookeanContact& law;
    double dt, normal = 0, tangential = 0;
    // An opening contact releases its spring energy (lost with the history).
    void open(std::size_t, const Vec3& xi_old) { tangential += 0.5 * law.kt * dot(xi_old, xi_old); }
    void contact(std::size_t k, std::int32_t i, std::int32_t j, const Vec3& d, double r2, const Vec3& v,
                 const ContactForce& cf, const Vec3& xi_old);
  };
  Observer observer(const ParticleState& p, const NeighborList& list, const HookeanContact& law, double dt) const {
    return Observer{p, list, law, dt};
  }
  void add(const Observer& o) {
    if (!started_) return;
    normal_ += o.normal;
    tangential_ += o.tangential;
  }
  // The contact forces (same as ContactForces' scalar path, one thread) with the dissipation
  // of this step added to the running totals. Fills stats.virial always.
  void contact_forces(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list, const HookeanContact& law,
                      double dt, ContactStepStats& stats);
  // Power of the boundaries this step, from the pair virial (all pair forces) and the state.
  void add_boundary_work(const ParticleState& p, const LeesEdwardsBox& box, const Tensor3& pair_virial, double dt);
  // Work of an affine change of L_y by the factor f at pair virial (x) pair stress.
  void add_volume_work(double ly_factor, const Tensor3& pair_virial, const ParticleState& p, const LeesEdwardsBox& box);
  void add_lubrication_dissipation(double d) { lubrication_ += d; }

  // Total mechanical energy now: peculiar kinetic + rotational + normal and tangential springs.
  static double energy(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list,
                       const HookeanContact& law);

  void begin(double energy_now);
  nlohmann::json report(double energy_now) const;

  // Running totals (for checkpoints).
  struct Totals {
    double work = 0, normal = 0, tangential = 0, lubrication = 0, energy_start = 0;
    bool started = false;
  };
  Totals totals() const { return {work_, normal_, tangential_, lubrication_, energy_start_, started_}; }
  void restore(const Totals& t) {
    work_ = t.work; normal_ = t.normal; tangential_ = t.tangential; lubrication_ = t.lubrication;
    energy_start_ = t.energy_start; started_ = t.started;
  }

 private:
  double work_ = 0, normal_ = 0, tangential_ = 0, lubrication_ = 0, energy_start_ = 0;
  bool started_ = false;
};

}  // namespace grains
