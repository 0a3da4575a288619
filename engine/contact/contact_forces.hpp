#pragma once
// The pair loop around the contact kernel: walks the neighbour list, applies the Hookean
// contact law to every listed pair, and accumulates forces, torques and (on the steps that
// ask for it) the contact stress sum. Threads split the pairs and write to private force
// buffers that are summed afterwards, so results do not depend on scheduling.
#include <array>
#include <cstdint>
#include <vector>

#include "contact/hookean_contact.hpp"
#include "neighbor/neighbor_list.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

// Sum over contacts of x_ij (x) F_ij (row index: component of x_ij), not yet divided by V.
using Tensor3 = std::array<double, 9>;

struct ContactStepStats {
  Tensor3 virial{};          // filled only when requested
  long contacts = 0;         // filled only when requested
  double max_overlap_ratio = 0;  // max delta / min(r_i, r_j)
  std::int32_t worst_i = -1, worst_j = -1;
  double worst_overlap = 0;
};

class ContactForces {
 public:
  // Overwrites p.force and p.torque with the contact forces.
  void compute(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
               const HookeanContact& law, double dt, int threads, bool with_stress,
               ContactStepStats& stats);

 private:
  template <bool kStress>
  void run(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
           const HookeanContact& law, double dt, int threads, ContactStepStats& stats);

  std::vector<std::vector<Vec3>> thread_force_, thread_torque_;
  std::vector<ContactStepStats> thread_stats_;
};

}  // namespace grains
