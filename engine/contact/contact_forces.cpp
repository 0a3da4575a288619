#include "contact/contact_forces.hpp"

#include <omp.h>

#include <algorithm>

namespace grains {

void ContactForces::compute(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
                            const HookeanContact& law, double dt, int threads, bool with_stress,
                            ContactStepStats& stats) {
  if (with_stress)
    run<true>(p, box, list, law, dt, threads, stats);
  else
    run<false>(p, box, list, law, dt, threads, stats);
}

template <bool kStress>
void ContactForces::run(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
                        const HookeanContact& law, double dt, int threads,
                        ContactStepStats& stats) {
  const std::size_t n = p.size();
  const std::size_t npairs = list.size();
  threads = std::max(1, threads);
  if (static_cast<int>(thread_force_.size()) < threads) {
    thread_force_.resize(threads);
    thread_torque_.resize(threads);
  }
  thread_stats_.assign(threads, ContactStepStats{});
  const std::int32_t* __restrict pi = list.pair_i.data();
  const std::int32_t* __restrict pj = list.pair_j.data();
  Vec3* __restrict hist = list.history.data();
  const Body* __restrict body = p.body.data();
  const double ly = box.ly, lx = box.lx, lz = box.lz, off = box.offset, jump = box.velocity_jump();

#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    // Thread 0 writes straight into the particle arrays; the others into private buffers.
    Vec3* f;
    Vec3* tq;
    if (t == 0) {
      f = p.force.data();
      tq = p.torque.data();
    } else {
      thread_force_[t].resize(n);
      thread_torque_[t].resize(n);
      f = thread_force_[t].data();
      tq = thread_torque_[t].data();
    }
    std::fill(f, f + n, Vec3{});
    std::fill(tq, tq + n, Vec3{});
    ContactStepStats local;
    const std::size_t lo = npairs * t / nt, hi = npairs * (t + 1) / nt;
    for (std::size_t k = lo; k < hi; ++k) {
      const std::int32_t i = pi[k], j = pj[k];
      const Body& a = body[i];
      const Body& b = body[j];
      Vec3 d{a.x - b.x, a.y - b.y, a.z - b.z};
      Vec3 v{a.vx - b.vx, a.vy - b.vy, a.vz - b.vz};
      // Lees-Edwards minimum image (inline copy of LeesEdwardsBox::minimum_image).
      if (d.y > 0.5 * ly) {
        d.y -= ly; d.x -= off; v.x -= jump;
      } else if (d.y < -0.5 * ly) {
        d.y += ly; d.x += off; v.x += jump;
      }
      d.x -= lx * std::nearbyint(d.x / lx);
      d.z -= lz * std::nearbyint(d.z / lz);
      const double r2 = dot(d, d);
      ContactForce cf;
      if (!hookean_contact(law, dt, d, r2, v, a.spin(), b.spin(), a.radius, b.radius, a.mass,
                           b.mass, hist[k], cf))
        continue;
      f[i] += cf.force;
      f[j] -= cf.force;
      tq[i] += cf.torque_i;
      tq[j] += cf.torque_j;
      const double overlap = a.radius + b.radius - std::sqrt(r2);
      const double ratio = overlap / std::min(a.radius, b.radius);
      if (!(ratio <= local.max_overlap_ratio)) {  // also catches NaN
        local.max_overlap_ratio = ratio;
        local.worst_i = i;
        local.worst_j = j;
        local.worst_overlap = overlap;
      }
      if constexpr (kStress) {
        const double dd[3] = {d.x, d.y, d.z};
        const double ff[3] = {cf.force.x, cf.force.y, cf.force.z};
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) local.virial[3 * r + c] += dd[r] * ff[c];
        ++local.contacts;
      }
    }
    thread_stats_[t] = local;
#pragma omp barrier
    if (nt > 1) {
#pragma omp for schedule(static)
      for (std::size_t i = 0; i < n; ++i)
        for (int s = 1; s < nt; ++s) {
          p.force[i] += thread_force_[s][i];
          p.torque[i] += thread_torque_[s][i];
        }
    }
  }

  stats = ContactStepStats{};
  for (const ContactStepStats& s : thread_stats_) {
    for (int c = 0; c < 9; ++c) stats.virial[c] += s.virial[c];
    stats.contacts += s.contacts;
    if (!(s.max_overlap_ratio <= stats.max_overlap_ratio)) {
      stats.max_overlap_ratio = s.max_overlap_ratio;
      stats.worst_i = s.worst_i;
      stats.worst_j = s.worst_j;
      stats.worst_overlap = s.worst_overlap;
    }
  }
}

}  // namespace grains
