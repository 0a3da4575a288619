// AVX-512 loops of the integrator: one particle per register. A particle's record is two rows,
// [x y z r vx vy vz m] and [wx wy wz 1/m 1/I . . .]; the kick multiplies [T | F] by
// [h/I | h/m] and adds the halves into the velocity and spin lanes; the drift adds v dt to the
// position lanes and the non-affine velocity times dt to the displacement. Every lane does the
// scalar loop's operation on the same operands (no FMA), so the bits are the same.
// Compiled with -mavx512f -mavx512dq -mavx512vl -ffp-contract=off; everything but the entry
// points is in an anonymous namespace, and no inline function of the shared headers is called.
#include <immintrin.h>

#include "core/avx512_ops.hpp"
#include "integrate/verlet_kernels.hpp"
#include "state/half_kick_avx512.hpp"

namespace grains::verlet {
namespace {

struct Consts {
  __m512d h, dt, gdot;
  __m512d upper;  // [lx ly lz . ...]
};

GRAINS_INLINE void kick_rows(const Consts& C, const Move& m, std::size_t i, __m512d& r0, __m512d& r1) {
  const __m256d f = _mm256_maskz_loadu_pd(0x7, &m.force[i].x);
  const __m256d t = _mm256_maskz_loadu_pd(0x7, &m.torque[i].x);
  avx512_kick_rows(C.h, _mm512_insertf64x4(_mm512_castpd256_pd512(t), f, 1), r0, r1);  // [T 0 | F 0]
}

template <bool kKick>
Moved move(const Move& m, std::size_t begin, std::size_t end) {
  Consts C;
  C.h = _mm512_set1_pd(m.h);
  C.dt = _mm512_set1_pd(m.dt);
  C.gdot = _mm512_set1_pd(m.shear_rate);
  C.upper = _mm512_setr_pd(m.lx, m.ly, m.lz, 0, 0, 0, 0, 0);
  const __m512d zero = _mm512_setzero_pd();
  const __m512i y_to_0 = _mm512_set1_epi64(1);
  Moved out;
  double max2 = 0;
  for (std::size_t i = begin; i < end; ++i) {
    double* row = &m.body[i].x;
    __m512d r0 = _mm512_load_pd(row);
    if constexpr (kKick) {
      __m512d r1 = _mm512_load_pd(row + 8);
      kick_rows(C, m, i, r0, r1);
      _mm512_store_pd(row + 8, r1);
    }
    // disp += (v - gdot y e_x) dt, x += v dt.
    const __m512d v = _mm512_shuffle_f64x2(r0, r0, 0x4E);  // [vx vy vz m x y z r]
    const __m512d gy = _mm512_mul_pd(C.gdot, _mm512_permutexvar_pd(y_to_0, r0));
    const __m512d u = _mm512_mask_sub_pd(v, 0x1, v, gy);
    // The displacement in scalars: 24-byte records, whose masked vector stores would block the
    // forwarding to the next particle's load.
    alignas(32) double du[4];
    _mm256_store_pd(du, _mm512_castpd512_pd256(_mm512_mul_pd(u, C.dt)));
    Vec3& d = m.displacement[i];
    d.x += du[0];
    d.y += du[1];
    d.z += du[2];
    r0 = _mm512_mask_add_pd(r0, 0x7, r0, _mm512_mul_pd(v, C.dt));
    _mm512_store_pd(row, r0);
    // d2 = (dx dx + dy dy) + dz dz; the finiteness test on (x + y) + z.
    const double d2 = d.x * d.x + d.y * d.y + d.z * d.z;
    const __m256d p = _mm512_castpd512_pd256(r0);
    const __m128d p_lo = _mm256_castpd256_pd128(p);
    const double s = _mm_cvtsd_f64(_mm_add_sd(_mm_add_sd(p_lo, _mm_unpackhi_pd(p_lo, p_lo)), _mm256_extractf128_pd(p, 1)));
    if (!(d2 < 1e300) || !__builtin_isfinite(s)) {
      out.finite = false;
      continue;
    }
    const __mmask8 outside =
        (_mm512_cmp_pd_mask(r0, C.upper, _CMP_GE_OQ) | _mm512_cmp_pd_mask(r0, zero, _CMP_LT_OQ)) & 0x7;
    if (outside) m.wrap(m.body[i], m.box);
    max2 = max2 < d2 ? d2 : max2;  // std::max(max2, d2)
  }
  out.max2 = max2;
  return out;
}

}  // namespace

void avx512_kick(const Move& m, std::size_t begin, std::size_t end) {
  Consts C;
  C.h = _mm512_set1_pd(m.h);
  for (std::size_t i = begin; i < end; ++i) {
    double* row = &m.body[i].x;
    __m512d r0 = _mm512_load_pd(row), r1 = _mm512_load_pd(row + 8);
    kick_rows(C, m, i, r0, r1);
    _mm512_store_pd(row, r0);
    _mm512_store_pd(row + 8, r1);
  }
}

Moved avx512_drift(const Move& m, std::size_t begin, std::size_t end) { return move<false>(m, begin, end); }
Moved avx512_kick_drift(const Move& m, std::size_t begin, std::size_t end) { return move<true>(m, begin, end); }

}  // namespace grains::verlet
