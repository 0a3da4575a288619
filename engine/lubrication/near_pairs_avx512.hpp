#pragma once
// The selection of the pairs in lubrication range and the values the lubrication keeps for them,
// on 8 listed pairs at a time: shared by the lubrication's own AVX-512 screen
// (lubrication_kernels_avx512.cpp) and the AVX-512 contact kernel that lists them on the way
// (forces/pair_loop_avx512.cpp), so that both make the same choice with the same operations.
// Include only from translation units compiled for AVX-512 (the code is in an unnamed
// namespace: each of them has its own copy, none reaches a portable caller).
#include <immintrin.h>

#include <cstddef>

#include "lubrication/lubrication_kernels.hpp"

namespace grains::lub {
namespace {

// Lanes in `valid` with separation d (minimum image; up / down: the lanes whose image crossed
// the sheared boundary upwards / downwards), radii ri, rj, particles iv, jv: those with gap
// h = |d| - ri - rj <= h_max are appended to o in lane order with d, ri, rj and the velocity
// shift of j's image (-jump up, +jump down).
inline __attribute__((always_inline)) void append_near_pairs(ScreenOutput& o, __m256i iv, __m256i jv, __m512d dx,
                                                             __m512d dy, __m512d dz, __m512d ri, __m512d rj,
                                                             __mmask8 up, __mmask8 down, __mmask8 valid,
                                                             double h_max, double jump) {
  const __m512d reach = _mm512_add_pd(_mm512_add_pd(ri, rj), _mm512_set1_pd(h_max));
  const __m512d r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
  const __mmask8 maybe =
      _mm512_cmp_pd_mask(r2, _mm512_mul_pd(_mm512_mul_pd(reach, reach), _mm512_set1_pd(1.0 + 1e-9)), _CMP_NGT_UQ) & valid;
  if (!maybe) return;
  const __m512d h = _mm512_sub_pd(_mm512_sub_pd(_mm512_sqrt_pd(r2), ri), rj);
  const __mmask8 keep = _mm512_cmp_pd_mask(h, _mm512_set1_pd(h_max), _CMP_NGT_UQ) & maybe;
  const __m512d dvx = _mm512_mask_blend_pd(down, _mm512_maskz_mov_pd(up, _mm512_set1_pd(-jump)), _mm512_set1_pd(jump));
  const std::size_t at = o.count;
  _mm256_mask_compressstoreu_epi32(o.i + at, keep, iv);
  _mm256_mask_compressstoreu_epi32(o.j + at, keep, jv);
  _mm512_mask_compressstoreu_pd(o.dx + at, keep, dx);
  _mm512_mask_compressstoreu_pd(o.dy + at, keep, dy);
  _mm512_mask_compressstoreu_pd(o.dz + at, keep, dz);
  _mm512_mask_compressstoreu_pd(o.dvx + at, keep, dvx);
  _mm512_mask_compressstoreu_pd(o.ri + at, keep, ri);
  _mm512_mask_compressstoreu_pd(o.rj + at, keep, rj);
  o.count = at + static_cast<std::size_t>(__builtin_popcount(keep));
}

}  // namespace
}  // namespace grains::lub
