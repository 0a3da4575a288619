#pragma once
// Contact number z = 2 C / N, and the same without rattlers. A rattler is a particle with
// fewer than two contacts, removed iteratively (removing one can make a neighbour a rattler);
// with friction two contacts can already hold a particle, so this is the usual frictional
// criterion.
#include "neighbor/neighbor_list.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

struct ContactNumber {
  double z = 0;                  // all particles counted
  double z_without_rattlers = 0; // contacts among non-rattlers per non-rattler
  double rattler_fraction = 0;
  long contacts = 0;
};

class ContactCounter {
 public:
  ContactNumber measure(const ParticleState& p, const LeesEdwardsBox& box, const NeighborList& list);

 private:
  std::vector<int> count_;
  std::vector<char> in_contact_, rattler_;
  std::vector<std::int32_t> queue_;
};

}  // namespace grains
