#include "core/simd.hpp"

#include <cstdlib>
#include <iostream>
#include <string>

namespace grains {

namespace {
SimdPath path_from_environment() {
  const char* env = std::getenv("GRAINS_SIMD");
  const std::string want = env ? env : "";
  if (want == "scalar") return SimdPath::Scalar;
  if (want == "avx512" && !avx512_supported())
    std::cerr << "[grains] GRAINS_SIMD=avx512 but this CPU (or build) has no AVX-512: using the scalar loops\n";
  else if (!want.empty() && want != "auto" && want != "avx512")
    std::cerr << "[grains] GRAINS_SIMD=" << want << " not understood (auto, avx512, scalar): using auto\n";
  return avx512_supported() ? SimdPath::Avx512 : SimdPath::Scalar;
}
}  // namespace

bool avx512_supported() {
#if defined(GRAINS_HAVE_AVX512_KERNEL)
  static const bool yes = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                          __builtin_cpu_supports("avx512vl");
  return yes;
#else
  return false;
#endif
}

SimdPath default_simd_path() {
  static const SimdPath k = path_from_environment();
  return k;
}

const char* simd_path_name(SimdPath k) { return k == SimdPath::Avx512 ? "avx512" : "scalar"; }

}  // namespace grains
