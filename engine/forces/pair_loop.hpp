#pragma once
// The contract between the pair-loop driver (contact_forces.cpp, portable) and the kernels that
// walk a range of the Verlet list (scalar in contact_forces.cpp; AVX-512 in
// pair_loop_avx512.cpp, compiled with -mavx512f -mavx512dq -mavx512vl and entered only when the
// CPU has them). Plain data only: the AVX-512 translation unit must not instantiate inline code
// that the portable ones share (the linker could keep its AVX-512 copy for everybody).
//
// A kernel evaluates the Hookean contact law of hookean_contact.hpp for pairs [begin, end) of
// the list with exactly the same floating-point operations in the same order (no FMA
// contraction), so the vector and scalar paths give the same forces, torques, springs and stress
// sum bit for bit.
#include <cstddef>
#include <cstdint>

#include "core/vec3.hpp"
#include "lubrication/lubrication_kernels.hpp"
#include "state/half_kick.hpp"
#include "state/particles.hpp"

namespace grains::pair_loop {

// Force and torque accumulated on one particle: one cache line, so that a pair adds to each of
// its particles with one vector load, add and store.
struct alignas(64) Wrench {
  double fx, fy, fz, pad0;
  double tx, ty, tz, pad1;
};
static_assert(sizeof(Wrench) == 64);

// Contact law and box, flattened for the kernels.
struct Params {
  double kn, friction, damping_coeff, tangential_damping, dt;
  double neg_kt;      // -k_t
  double neg_inv_kt;  // -1 / k_t
  double lx, lz, inv_lx, inv_lz;
  double ly, half_ly, offset, jump;  // Lees-Edwards: image shift and velocity jump across y
};

// What the kernel walks and where it writes.
struct Range {
  const Body* body;
  const std::int32_t* pair_i;
  const std::int32_t* pair_j;
  const std::int32_t* dest_j;  // where the j side of pair k accumulates; null: pair_j itself
  Vec3* history;
  Wrench* wrench;
  std::size_t begin, end;
  std::size_t prefetch;  // pairs ahead to prefetch partners' rows for (0: none; all in cache)
  // Wet scenes (the *_near kernels): the pairs with gap h <= near_h_max, appended in list order
  // to `near` exactly as lub::Kernels::screen selects and describes them (lubrication_kernels.hpp),
  // from the distances the contact screen computes anyway; null: none.
  lub::ScreenOutput* near = nullptr;
  double near_h_max = 0;
};

// Per-thread results; the kernels add to what is there.
struct Accum {
  double virial[9] = {};        // sum x_ij (x) F_ij (only with stress)
  long contacts = 0;            // (only with stress)
  double max_ratio = 0;         // largest overlap / min(r_i, r_j)
  double worst_overlap = 0;
  std::int64_t worst_k = -1;    // the pair that has it (first in list order)
  std::int64_t nan_k = -1;      // first pair whose overlap is not a number
};

// Nearest integer of v for |v| < 2^51 (round half to even, as nearbyint in the default
// rounding mode), without a libm call: the portable x86-64 baseline has no rounding instruction.
inline double round_nearest(double v) {
  constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52
  return (v + kMagic) - kMagic;
}

#if defined(__x86_64__) || defined(__i386__)
// AVX-512 kernels (pair_loop_avx512.cpp). Process pairs from r.begin and return the first pair
// not processed (the caller finishes any tail with the scalar kernel; today they do them all).
std::size_t avx512_forces(const Params& p, const Range& r, Accum& a);
std::size_t avx512_forces_stress(const Params& p, const Range& r, Accum& a);
std::size_t avx512_forces_spill(const Params& p, const Range& r, Accum& a);
std::size_t avx512_forces_spill_stress(const Params& p, const Range& r, Accum& a);
// One range (no spill slots), also listing the pairs near contact into r.near.
std::size_t avx512_forces_near(const Params& p, const Range& r, Accum& a);
std::size_t avx512_forces_stress_near(const Params& p, const Range& r, Accum& a);
// Particles [lo, hi): force and torque out of the rows, rows cleared, and the epilogue `kicks`
// (state/half_kick.hpp: kicks.times half kicks of kicks.h with the new force and torque; none
// when times is 0), the same bits as kick_one.
void avx512_write_out(Wrench* w, Vec3* force, Vec3* torque, Body* body, HalfKicks kicks, std::int32_t lo,
                      std::int32_t hi);
#endif

}  // namespace grains::pair_loop
