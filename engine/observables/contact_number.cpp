#include "observables/contact_number.hpp"

namespace grains {

ContactNumber ContactCounter::measure(const ParticleState& p, const LeesEdwardsBox& box,
                                      const NeighborList& list) {
  const std::size_t n = p.size(), np = list.size();
  count_.assign(n, 0);
  in_contact_.assign(np, 0);
  rattler_.assign(n, 0);
  ContactNumber out;
  for (std::size_t k = 0; k < np; ++k) {
    const Body& a = p.body[list.pair_i[k]];
    const Body& b = p.body[list.pair_j[k]];
    double dvx;
    const Vec3 d = box.minimum_image({a.x - b.x, a.y - b.y, a.z - b.z}, dvx);
    const double s = a.radius + b.radius;
    if (dot(d, d) < s * s) {
      in_contact_[k] = 1;
      ++count_[list.pair_i[k]];
      ++count_[list.pair_j[k]];
      ++out.contacts;
    }
  }
  out.z = n ? 2.0 * out.contacts / n : 0.0;

  // Iterative rattler removal.
  queue_.clear();
  for (std::size_t i = 0; i < n; ++i)
    if (count_[i] < 2) {
      rattler_[i] = 1;
      queue_.push_back(static_cast<std::int32_t>(i));
    }
  long live = out.contacts;
  while (!queue_.empty()) {
    // Remove the contacts of the current rattlers, then find the new ones.
    for (std::size_t k = 0; k < np; ++k) {
      if (!in_contact_[k]) continue;
      const std::int32_t i = list.pair_i[k], j = list.pair_j[k];
      if (rattler_[i] || rattler_[j]) {
        in_contact_[k] = 0;
        --live;
        --count_[i];
        --count_[j];
      }
    }
    queue_.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (!rattler_[i] && count_[i] < 2) {
        rattler_[i] = 1;
        queue_.push_back(static_cast<std::int32_t>(i));
      }
  }
  long nr = 0;
  for (std::size_t i = 0; i < n; ++i) nr += rattler_[i];
  out.rattler_fraction = n ? static_cast<double>(nr) / n : 0.0;
  out.z_without_rattlers = (n - nr) ? 2.0 * live / static_cast<double>(n - nr) : 0.0;
  return out;
}

}  // namespace grains
