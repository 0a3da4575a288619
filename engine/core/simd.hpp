#pragma once
// Which implementation runs the hot loops (the pair loop, the integrator): the portable scalar
// one, or the AVX-512 one, compiled in its own translation units and entered only when the CPU
// has AVX-512 F/DQ/VL. Both give the same bits (tests/test_performance_paths.cpp).
// GRAINS_SIMD=scalar in the environment forces the portable loops.
namespace grains {

enum class SimdPath { Scalar, Avx512 };

// AVX-512 F/DQ/VL present (and the kernels compiled in).
bool avx512_supported();
// AVX-512 when supported, unless the environment says GRAINS_SIMD=scalar (read once).
SimdPath default_simd_path();
const char* simd_path_name(SimdPath k);

}  // namespace grains
