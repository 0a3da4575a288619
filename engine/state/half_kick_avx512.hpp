#pragma once
// kick_one (state/half_kick.hpp) on a particle's record in registers, for the AVX-512 loops that
// kick (integrate/velocity_verlet_avx512.cpp; the pair loop's write-out, forces/
// pair_loop_avx512.cpp): the record's rows are r0 = [x y z r vx vy vz m] and
// r1 = [wx wy wz 1/m 1/I . . .]; tf = [T 0 | F 0]. [T | F] times [h/I | h/m], added into the spin
// and velocity lanes: the scalar operations on the same operands (no FMA), so the same bits.
// Include only from translation units compiled for AVX-512 (unnamed namespace, like
// core/avx512_ops.hpp).
#include <immintrin.h>

#include "core/avx512_ops.hpp"

namespace grains {
namespace {

GRAINS_INLINE void avx512_kick_rows(__m512d h, __m512d tf, __m512d& r0, __m512d& r1, int times = 1) {
  const __m512d k = _mm512_permutexvar_pd(_mm512_setr_epi64(4, 4, 4, 4, 3, 3, 3, 3), _mm512_mul_pd(h, r1));
  const __m512d dv = _mm512_mul_pd(k, tf);  // [h/I T 0 | h/m F 0]
  for (int n = 0; n < times; ++n) {
    r0 = _mm512_mask_add_pd(r0, 0x70, r0, dv);
    r1 = _mm512_mask_add_pd(r1, 0x07, r1, dv);
  }
}

}  // namespace
}  // namespace grains
