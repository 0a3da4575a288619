#pragma once
// One binary collision, measured (MODEL.md §10): two spheres in an empty box approach along x
// at relative normal speed vn0 with a relative tangential (y) speed vt0, and the engine steps
// them to separation. The normal and tangential restitution coefficients are read off the line
// of centres and the contact-point slip after separation. Used by the contact-law tests
// (against analytic results) and by `grains_bench collision` (against the time step).
#include "scene/scene.hpp"

namespace grains {

struct CollisionResult {
  double e_n = 0, e_t = 0;  // -v_n(after)/v_n(before), -w(after)/w(before) of the contact-point slip
  long contact_steps = 0;   // steps with a negative gap
};

// scene: the contact law and the time step (its particles and protocol are not used).
// gap: the initial surface gap; which fraction of a step the contact starts in depends on it
// (at large dt the restitution depends on that phase: average over it for a flow's collisions).
CollisionResult binary_collision(const Scene& scene, double ri, double rj, double vn0, double vt0, double gap = 0.001);

}  // namespace grains
