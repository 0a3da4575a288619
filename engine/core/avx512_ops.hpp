#pragma once
// Short names for the AVX-512 operations the vector kernels are written in. Include only from
// translation units compiled for AVX-512 (forces/pair_loop_avx512.cpp,
// lubrication/lubrication_kernels_avx512.cpp, integrate/velocity_verlet_avx512.cpp): the
// functions are in an unnamed namespace, so each of them has its own copy and none can reach a
// portable caller through the linker.
#include <immintrin.h>

#define GRAINS_INLINE inline __attribute__((always_inline))

namespace grains {
namespace {
GRAINS_INLINE __m512d add(__m512d a, __m512d b) { return _mm512_add_pd(a, b); }
GRAINS_INLINE __m512d sub(__m512d a, __m512d b) { return _mm512_sub_pd(a, b); }
GRAINS_INLINE __m512d mul(__m512d a, __m512d b) { return _mm512_mul_pd(a, b); }
GRAINS_INLINE __m512d set1(double v) { return _mm512_set1_pd(v); }
}  // namespace
}  // namespace grains
