#pragma once
// A plain, one-thread walk over the neighbour list with the contact kernel, for the steps on
// which an observable needs each pair's force (per-particle stress, energy balance): it gives
// the same forces, torques, springs and step statistics as ContactForces' scalar path, and hands
// every pair to the observer.
//
//   observer.open(k, xi_old)                       a listed pair that is not (or no longer) in contact
//   observer.contact(k, i, j, d, r2, v, cf, xi_old) a contact; d = x_i - x_j, v = v_i - v_j (LE image)
//
// The hot loop of ordinary steps stays ContactForces; this is for observing steps only. Any
// combination of observers shares one walk (ObserverSet).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <tuple>

#include "forces/contact_forces.hpp"
#include "contact/hookean_contact.hpp"
#include "neighbor/neighbor_list.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

template <class Observer>
void observed_pair_loop(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list, const HookeanContact& law,
                        double dt, ContactStepStats& stats, Observer& observer) {
  stats = ContactStepStats{};
  std::fill(p.force.begin(), p.force.end(), Vec3{});
  std::fill(p.torque.begin(), p.torque.end(), Vec3{});
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::int32_t i = list.pair_i[k], j = list.pair_j[k];
    const Body& a = p.body[i];
    const Body& b = p.body[j];
    double dvx;
    const Vec3 d = box.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    const Vec3 v{a.vx - b.vx + dvx, a.vy - b.vy, a.vz - b.vz};
    const double r2 = dot(d, d);
    const Vec3 xi_old = list.history[k];
    ContactForce cf;
    if (!hookean_contact(law, dt, d, r2, v, a.spin(), b.spin(), a.radius, b.radius, a.mass, b.mass, list.history[k],
                         cf)) {
      observer.open(k, xi_old);
      continue;
    }
    p.force[i] += cf.force;
    p.force[j] -= cf.force;
    p.torque[i] += cf.torque_i;
    p.torque[j] += cf.torque_j;
    const double overlap = a.radius + b.radius - std::sqrt(r2);
    const double ratio = overlap / std::min(a.radius, b.radius);
    if (!(ratio <= stats.max_overlap_ratio)) {
      stats.max_overlap_ratio = ratio;
      stats.worst_i = i;
      stats.worst_j = j;
      stats.worst_overlap = overlap;
    }
    add_pair_virial(stats.virial.data(), d, cf.force);
    ++stats.contacts;
    observer.contact(k, i, j, d, r2, v, cf, xi_old);
  }
}

// Several observers on one walk (energy audit and per-particle stress on the same step): each
// sees every pair, in list order; a null one is not observing this step.
template <class... Observers>
struct ObserverSet {
  std::tuple<Observers*...> observers;
  void open(std::size_t k, const Vec3& xi_old) {
    std::apply([&](auto*... o) { ((o ? o->open(k, xi_old) : void()), ...); }, observers);
  }
  void contact(std::size_t k, std::int32_t i, std::int32_t j, const Vec3& d, double r2, const Vec3& v,
               const ContactForce& cf, const Vec3& xi_old) {
    std::apply([&](auto*... o) { ((o ? o->contact(k, i, j, d, r2, v, cf, xi_old) : void()), ...); }, observers);
  }
};

}  // namespace grains
