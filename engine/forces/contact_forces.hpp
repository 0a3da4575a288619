#pragma once
// The pair loop around the contact kernel: walks the neighbour list, applies the Hookean
// contact law to every listed pair, and accumulates forces, torques and (on the steps that
// ask for it) the contact stress sum.
//
// Two implementations of the same arithmetic walk the pairs: a portable scalar loop over
// hookean_contact(), and an AVX-512 kernel (pair_loop_avx512.cpp) chosen at run time when the
// CPU has it. They agree bit for bit on forces, torques and springs (tests/
// test_performance_paths.cpp); GRAINS_SIMD=scalar in the environment forces the scalar one.
//
// Threads: the list (sorted by i) is cut into one range of rows per thread with equal pair
// counts. A thread adds into the shared per-particle accumulator for the particles of its own
// rows, which no other thread touches as i; a partner j beyond its rows goes to a private spill
// slot (precomputed per list build), folded in after a barrier. So only boundary particles are
// duplicated, and the result does not depend on scheduling.
//
// Options of the pair loop (the stress sum; later per-particle stresses for banding profiles)
// are template flags of the kernels (kStress, ...), so the dry path does not pay for them.
#include <array>
#include <cstdint>
#include <vector>

#include "contact/hookean_contact.hpp"
#include "forces/pair_loop.hpp"
#include "core/simd.hpp"
#include "core/tensor3.hpp"
#include "neighbor/neighbor_list.hpp"
#include "state/half_kick.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

// Virials (core/tensor3.hpp): sum over contacts of x_ij (x) F_ij (row index: component of
// x_ij), not yet divided by V.

struct ContactStepStats {
  Tensor3 virial{};          // filled only when requested
  long contacts = 0;         // filled only when requested
  double max_overlap_ratio = 0;  // max delta / min(r_i, r_j); NaN when some overlap is NaN
  std::int32_t worst_i = -1, worst_j = -1;  // the pair with it (first in list order; or the first NaN)
  double worst_overlap = 0;
};

// Which implementation walks the pairs (core/simd.hpp).
using PairKernel = SimdPath;

class ContactForces {
 public:
  ContactForces();  // default_kernel()

  // Overwrites p.force and p.torque with the contact forces. The pass that writes them out ends
  // with an epilogue, chosen at compile time: none, or the half kicks `kicks` (state/
  // half_kick.hpp; kicks.times > 0) with the new force and torque, the same bits as the
  // integrator's kick pass, one pass over the particles less (2: the next step's first half kick
  // too, as its own pass would).
  // near (wet scenes): also list the pairs with gap <= near_h_max into it, as the lubrication's
  // screen would (lub::Kernels::screen: the same pairs and values, in list order), when the
  // AVX-512 kernel runs on one thread; returns whether it did (else near is untouched).
  bool compute(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
               const HookeanContact& law, double dt, int threads, bool with_stress,
               ContactStepStats& stats, HalfKicks kicks = {}, lub::ScreenOutput* near = nullptr,
               double near_h_max = 0);

  // The particle ranges of the threads of the last call (threads + 1 bounds), for the
  // integrator to move each thread's own particles; null with one thread or before a call
  // for these n and threads.
  const std::int32_t* thread_rows(std::size_t n, int threads) const {
    return threads > 1 && plan_threads_ == threads && plan_n_ == n ? row_.data() : nullptr;
  }

  PairKernel kernel() const { return kernel_; }
  // Throws InputError when asked for AVX-512 on a CPU without it.
  void set_kernel(PairKernel k);

  // AVX-512 F/DQ/VL present (and the kernel compiled in).
  static bool avx512_supported();
  // AVX-512 when supported, unless the environment says GRAINS_SIMD=scalar (read once).
  static PairKernel default_kernel();
  static const char* kernel_name(PairKernel k);

 private:
  template <bool kStress, bool kKick>
  bool run(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
           const HookeanContact& law, double dt, int threads, ContactStepStats& stats, HalfKicks kicks,
           lub::ScreenOutput* near, double near_h_max);
  // Thread ranges and spill slots for this list and thread count (kept until either changes).
  void plan(const NeighborList& list, std::size_t n, int threads);

  PairKernel kernel_;
  std::vector<pair_loop::Wrench> wrench_;  // n particles, then the spill slots; zero between calls
  std::vector<pair_loop::Accum> accum_;    // one per range

  std::uint64_t plan_generation_ = 0;
  int plan_threads_ = 0;
  std::size_t plan_n_ = 0, plan_pairs_ = 0;
  std::vector<std::int32_t> row_;          // range r owns rows [row_[r], row_[r+1])
  std::vector<std::size_t> first_pair_;    // and pairs [first_pair_[r], first_pair_[r+1])
  std::vector<std::int32_t> dest_j_;       // per pair: j, or n + spill slot (threads > 1)
  std::vector<std::int32_t> spill_target_; // per slot: the particle it adds to
  std::vector<std::size_t> spill_begin_;   // range r's slots: [spill_begin_[r], spill_begin_[r+1])
  std::vector<std::int32_t> scratch_;
};

}  // namespace grains
