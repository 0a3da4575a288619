#pragma once
// A protocol is the controller of the run: it owns the imposed shear rate and the box
// volume and may change them each step from the measured stress (HOOMD's "updater").
// It declares, step by step, whether it needs the stress and whether it acts, so a fixed-volume
// run never pays for a stress it does not use, and a fixed-normal-stress run pays for it only on
// the steps its controller acts.
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "observables/stress.hpp"
#include "scene/scene.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

class Protocol {
 public:
  virtual ~Protocol() = default;
  virtual std::string name() const = 0;
  // Whether the coming step's update() uses the pair stress (the pair loop then accumulates it).
  virtual bool needs_stress_this_step() const { return false; }
  // Whether the coming step's update() may change particles, the box's ly or its shear rate
  // (then the engine does not apply the next step's first half kick ahead of it).
  virtual bool changes_state_this_step() const { return true; }
  // Called once the shear starts.
  virtual void start(LeesEdwardsBox& box) = 0;
  // Called after the force evaluation of every step; stress is the pair stress of this step
  // when needs_stress_this_step() said so before it, else null. May change box.ly (affine remap of y) and
  // box.shear_rate.
  virtual void update(ParticleState& p, LeesEdwardsBox& box, const StressTensor* stress, double dt) {
    (void)p; (void)box; (void)stress; (void)dt;
  }
  // Start-up phase (fixed normal stress): samples taken during it are not averaged.
  virtual bool in_startup() const { return false; }
  virtual double startup_end_strain() const { return 0; }
  // Flow arrest (fixed shear stress): the run stops and reports it.
  virtual bool arrested() const { return false; }
  // The measured window starts: controllers begin their set-point statistics.
  virtual void begin_measurement() {}
  // How well the set point held over the measured window, for the summary (null: nothing).
  virtual nlohmann::json report() const { return nullptr; }
  // Controller state for checkpoints.
  virtual nlohmann::json state() const { return nlohmann::json::object(); }
  virtual void restore(const nlohmann::json& s) { (void)s; }
};

std::unique_ptr<Protocol> make_protocol(const Scene& scene);

}  // namespace grains
