#include "forces/contact_forces.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <limits>
#include <string>

#include "core/error.hpp"

namespace grains {

using pair_loop::Accum;
using pair_loop::Params;
using pair_loop::Range;
using pair_loop::Wrench;

namespace {

// The scalar kernel: pairs [from, r.end) through hookean_contact(). Same operations as the
// AVX-512 kernel, pair for pair.
template <bool kStress, bool kSpill>
void scalar_pairs(const Params& P, const HookeanContact& law, const Range& r, std::size_t from, Accum& acc) {
  const Body* __restrict body = r.body;
  Wrench* __restrict w = r.wrench;
  Vec3* __restrict hist = r.history;
  for (std::size_t k = from; k < r.end; ++k) {
    const std::int32_t i = r.pair_i[k], j = r.pair_j[k];
    const Body& a = body[i];
    const Body& b = body[j];
    Vec3 d{a.x - b.x, a.y - b.y, a.z - b.z};
    Vec3 v{a.vx - b.vx, a.vy - b.vy, a.vz - b.vz};
    // Lees-Edwards minimum image (LeesEdwardsBox::minimum_image, inlined; for a listed pair
    // rounding d.x * (1/L) picks the same image as d.x / L).
    if (d.y > P.half_ly) {
      d.y -= P.ly; d.x -= P.offset; v.x -= P.jump;
    } else if (d.y < -P.half_ly) {
      d.y += P.ly; d.x += P.offset; v.x += P.jump;
    }
    d.x -= P.lx * pair_loop::round_nearest(d.x * P.inv_lx);
    d.z -= P.lz * pair_loop::round_nearest(d.z * P.inv_lz);
    const double r2 = dot(d, d);
    ContactForce cf;
    if (!hookean_contact(law, P.dt, d, r2, v, a.spin(), b.spin(), a.radius, b.radius, a.mass, b.mass, hist[k], cf))
      continue;
    Wrench& wi = w[i];
    wi.fx += cf.force.x; wi.fy += cf.force.y; wi.fz += cf.force.z;
    wi.tx += cf.torque_i.x; wi.ty += cf.torque_i.y; wi.tz += cf.torque_i.z;
    Wrench& wj = w[kSpill ? r.dest_j[k] : j];
    wj.fx -= cf.force.x; wj.fy -= cf.force.y; wj.fz -= cf.force.z;
    wj.tx += cf.torque_j.x; wj.ty += cf.torque_j.y; wj.tz += cf.torque_j.z;
    const double overlap = a.radius + b.radius - std::sqrt(r2);
    const double ratio = overlap / std::min(a.radius, b.radius);
    if (ratio > acc.max_ratio) {
      acc.max_ratio = ratio;
      acc.worst_overlap = overlap;
      acc.worst_k = static_cast<std::int64_t>(k);
    }
    if (ratio != ratio && acc.nan_k < 0) acc.nan_k = static_cast<std::int64_t>(k);
    if constexpr (kStress) {
      add_pair_virial(acc.virial, d, cf.force);
      ++acc.contacts;
    }
  }
}

using VectorKernel = std::size_t (*)(const Params&, const Range&, Accum&);

VectorKernel vector_kernel(PairKernel k, bool stress, bool spill, bool near) {
#if defined(GRAINS_HAVE_AVX512_KERNEL)
  if (k == PairKernel::Avx512) {
    if (spill) return stress ? pair_loop::avx512_forces_spill_stress : pair_loop::avx512_forces_spill;
    if (near) return stress ? pair_loop::avx512_forces_stress_near : pair_loop::avx512_forces_near;
    return stress ? pair_loop::avx512_forces_stress : pair_loop::avx512_forces;
  }
#else
  (void)k; (void)stress; (void)spill; (void)near;
#endif
  return nullptr;
}

}  // namespace

bool ContactForces::avx512_supported() { return grains::avx512_supported(); }

PairKernel ContactForces::default_kernel() { return default_simd_path(); }

const char* ContactForces::kernel_name(PairKernel k) { return simd_path_name(k); }

ContactForces::ContactForces() : kernel_(default_kernel()) {}

void ContactForces::set_kernel(PairKernel k) {
  if (k == PairKernel::Avx512 && !avx512_supported()) throw InputError("the AVX-512 pair loop needs a CPU with AVX-512 F/DQ/VL");
  kernel_ = k;
}

bool ContactForces::compute(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
                            const HookeanContact& law, double dt, int threads, bool with_stress,
                            ContactStepStats& stats, HalfKicks kicks, lub::ScreenOutput* near,
                            double near_h_max) {
  const bool kick = kicks.times > 0;
  if (with_stress)
    return kick ? run<true, true>(p, box, list, law, dt, threads, stats, kicks, near, near_h_max)
                : run<true, false>(p, box, list, law, dt, threads, stats, kicks, near, near_h_max);
  return kick ? run<false, true>(p, box, list, law, dt, threads, stats, kicks, near, near_h_max)
              : run<false, false>(p, box, list, law, dt, threads, stats, kicks, near, near_h_max);
}

void ContactForces::plan(const NeighborList& list, std::size_t n, int nt) {
  const std::size_t np = list.size();
  if (plan_generation_ == list.generation() && plan_generation_ != 0 && plan_threads_ == nt && plan_n_ == n &&
      plan_pairs_ == np && wrench_.size() >= n)
    return;
  const std::int32_t* pi = list.pair_i.data();
  row_.assign(nt + 1, 0);
  first_pair_.assign(nt + 1, 0);
  row_[nt] = static_cast<std::int32_t>(n);
  first_pair_[nt] = np;
  for (int t = 1; t < nt; ++t) {
    // Equal pair counts; a row (all pairs of one i) is never split.
    std::int32_t row = np ? (np * t / nt < np ? pi[np * t / nt] : static_cast<std::int32_t>(n))
                          : static_cast<std::int32_t>(n * t / nt);
    row = std::max(row, row_[t - 1]);
    row_[t] = row;
    first_pair_[t] = static_cast<std::size_t>(std::lower_bound(pi, pi + np, row) - pi);
  }
  spill_begin_.assign(nt + 1, 0);
  spill_target_.clear();
  if (nt > 1) {
    dest_j_.resize(np);
    for (int t = 0; t < nt; ++t) {
      const std::int32_t hi = row_[t + 1];
      scratch_.clear();
      for (std::size_t k = first_pair_[t]; k < first_pair_[t + 1]; ++k)
        if (list.pair_j[k] >= hi) scratch_.push_back(list.pair_j[k]);
      std::sort(scratch_.begin(), scratch_.end());
      scratch_.erase(std::unique(scratch_.begin(), scratch_.end()), scratch_.end());
      const std::size_t base = spill_target_.size();
      spill_begin_[t] = base;
      spill_target_.insert(spill_target_.end(), scratch_.begin(), scratch_.end());
      for (std::size_t k = first_pair_[t]; k < first_pair_[t + 1]; ++k) {
        const std::int32_t j = list.pair_j[k];
        dest_j_[k] = j < hi ? j
                            : static_cast<std::int32_t>(
                                  n + base + (std::lower_bound(scratch_.begin(), scratch_.end(), j) - scratch_.begin()));
      }
    }
    spill_begin_[nt] = spill_target_.size();
  } else {
    dest_j_.clear();
  }
  wrench_.assign(n + spill_target_.size(), Wrench{});
  plan_generation_ = list.generation();
  plan_threads_ = nt;
  plan_n_ = n;
  plan_pairs_ = np;
}

template <bool kStress, bool kKick>
bool ContactForces::run(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
                        const HookeanContact& law, double dt, int threads, ContactStepStats& stats,
                        HalfKicks kicks, lub::ScreenOutput* near, double near_h_max) {
  const std::size_t n = p.size();
  const int nt = std::max(1, threads);
  plan(list, n, nt);
  accum_.assign(nt, Accum{});

  Params P;
  P.kn = law.kn;
  P.friction = law.friction;
  P.damping_coeff = law.damping_coeff;
  P.tangential_damping = law.tangential_damping;
  P.dt = dt;
  P.neg_kt = -law.kt;
  P.neg_inv_kt = -1.0 / law.kt;
  P.lx = box.lx;
  P.lz = box.lz;
  P.inv_lx = 1.0 / box.lx;
  P.inv_lz = 1.0 / box.lz;
  P.ly = box.ly;
  P.half_ly = 0.5 * box.ly;
  P.offset = box.offset;
  P.jump = box.velocity_jump();

  const bool spill = nt > 1;
  // The near pairs only from the one-range vector kernel (it lists them in list order).
  const VectorKernel vec = vector_kernel(kernel_, kStress, spill, near != nullptr && !spill);
  const bool listing = near != nullptr && !spill && vec != nullptr;
  if (listing) near->count = 0;
  Wrench* __restrict w = wrench_.data();
  Vec3* __restrict force = p.force.data();
  Vec3* __restrict torque = p.torque.data();

  // Beyond the L2 cache the partners' rows are prefetched some chunks ahead.
  const std::size_t prefetch = n * (sizeof(Body) + sizeof(Wrench)) > (std::size_t{1} << 20) ? 64 : 0;
  auto pairs = [&](int r) {
    const Range R{p.body.data(), list.pair_i.data(), list.pair_j.data(), spill ? dest_j_.data() : nullptr,
                  list.history.data(), w, first_pair_[r], first_pair_[r + 1], prefetch,
                  listing ? near : nullptr, near_h_max};
    Accum& acc = accum_[r];
    const std::size_t from = vec ? vec(P, R, acc) : R.begin;
    if (spill)
      scalar_pairs<kStress, true>(P, law, R, from, acc);
    else
      scalar_pairs<kStress, false>(P, law, R, from, acc);
  };
  // Range r's particles: fold in the spill slots of the ranges before it, copy out, clear.
  auto finish = [&](int r) {
    const std::int32_t lo = row_[r], hi = row_[r + 1];
    for (int s = 0; s < r; ++s) {
      const std::int32_t* first = spill_target_.data() + spill_begin_[s];
      const std::int32_t* last = spill_target_.data() + spill_begin_[s + 1];
      for (const std::int32_t* q = std::lower_bound(first, last, lo); q != last && *q < hi; ++q) {
        Wrench& dst = w[*q];
        Wrench& src = w[n + (q - spill_target_.data())];
        dst.fx += src.fx; dst.fy += src.fy; dst.fz += src.fz;
        dst.tx += src.tx; dst.ty += src.ty; dst.tz += src.tz;
        src = Wrench{};
      }
    }
#if defined(GRAINS_HAVE_AVX512_KERNEL)
    if (vec) {
      pair_loop::avx512_write_out(w, force, torque, p.body.data(), kicks, lo, hi);
      return;
    }
#endif
    if constexpr (kKick) {  // the epilogue: the half kicks with the new force and torque
      Body* __restrict body = p.body.data();
      for (std::int32_t m = lo; m < hi; ++m) {
        const Vec3 f{w[m].fx, w[m].fy, w[m].fz}, t{w[m].tx, w[m].ty, w[m].tz};
        force[m] = f;
        torque[m] = t;
        w[m] = Wrench{};
        for (int k = 0; k < kicks.times; ++k) kick_one(body[m], f, t, kicks.h);
      }
      return;
    }
    for (std::int32_t m = lo; m < hi; ++m) {
      force[m] = Vec3{w[m].fx, w[m].fy, w[m].fz};
      torque[m] = Vec3{w[m].tx, w[m].ty, w[m].tz};
      w[m] = Wrench{};
    }
  };

  if (nt == 1) {
    pairs(0);
    finish(0);
  } else {
#pragma omp parallel num_threads(nt)
    {
      const int t = omp_get_thread_num(), m = omp_get_num_threads();
      for (int r = t; r < nt; r += m) pairs(r);
#pragma omp barrier
      for (int r = t; r < nt; r += m) finish(r);
    }
  }

  stats = ContactStepStats{};
  std::int64_t worst = -1, nan = -1;
  for (const Accum& a : accum_) {
    for (int c = 0; c < 9; ++c) stats.virial[c] += a.virial[c];
    stats.contacts += a.contacts;
    if (a.worst_k >= 0 && a.max_ratio > stats.max_overlap_ratio) {
      stats.max_overlap_ratio = a.max_ratio;
      stats.worst_overlap = a.worst_overlap;
      worst = a.worst_k;
    }
    if (nan < 0 && a.nan_k >= 0) nan = a.nan_k;
  }
  if (nan >= 0) {
    stats.max_overlap_ratio = std::numeric_limits<double>::quiet_NaN();
    stats.worst_overlap = std::numeric_limits<double>::quiet_NaN();
    worst = nan;
  }
  if (worst >= 0) {
    stats.worst_i = list.pair_i[worst];
    stats.worst_j = list.pair_j[worst];
  }
  return listing;
}

}  // namespace grains
