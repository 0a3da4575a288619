// AVX-512 implementation of lubrication_kernels.hpp: lane l of each vector does what the scalar
// kernels (lubrication_kernels.cpp) do for lane l, operation for operation (no FMA), so both
// give the same bits. Compiled for AVX-512 F/DQ/VL, entered only when the CPU has them.
#include <immintrin.h>

#include "core/avx512_ops.hpp"
#include "lubrication/lubrication_kernels.hpp"
#include "lubrication/near_pairs_avx512.hpp"
#include "state/particles.hpp"

namespace grains::lub {
namespace {

GRAINS_INLINE __m512d dot3(__m512d ax, __m512d ay, __m512d az, __m512d bx, __m512d by, __m512d bz) {
  return add(add(mul(ax, bx), mul(ay, by)), mul(az, bz));
}
GRAINS_INLINE double lanes_total(__m512d v) {
  alignas(64) double a[kLanes];
  _mm512_store_pd(a, v);
  return reduce8(a);
}

constexpr double kMagic = 6755399441055744.0;  // as in the scalar kernel

// dv - l * round(dv / l), the quotient's rounding taken from dv * (1 / l) unless a lane's
// product lies within 1e-9 of a half-integer, where the two roundings could differ (never in
// practice): then from the exact quotient, as the scalar kernel does always.
GRAINS_INLINE __m512d wrap(__m512d dv, double l, double inv_l) {
  __m512d t = mul(dv, set1(inv_l));
  const __m512d frac = _mm512_abs_pd(sub(t, _mm512_roundscale_pd(t, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)));
  if (_mm512_cmp_pd_mask(frac, set1(0.5 - 1e-9), _CMP_GT_OQ)) t = _mm512_div_pd(dv, set1(l));
  return sub(dv, mul(set1(l), sub(add(t, set1(kMagic)), set1(kMagic))));
}

// x, y, z and radius of the 8 particles idx[0..7] (each Body starts with them): eight 32-byte
// rows, transposed in registers (cheaper here than four gathers).
struct Rows {
  __m512d x, y, z, r;
};
GRAINS_INLINE Rows load_rows(const Body* body, const std::int32_t* idx) {
  auto row = [&](int l) { return _mm256_loadu_pd(&body[idx[l]].x); };
  const __m512d r01 = _mm512_insertf64x4(_mm512_castpd256_pd512(row(0)), row(1), 1);
  const __m512d r23 = _mm512_insertf64x4(_mm512_castpd256_pd512(row(2)), row(3), 1);
  const __m512d r45 = _mm512_insertf64x4(_mm512_castpd256_pd512(row(4)), row(5), 1);
  const __m512d r67 = _mm512_insertf64x4(_mm512_castpd256_pd512(row(6)), row(7), 1);
  const __m512i first = _mm512_setr_epi64(0, 4, 8, 12, 1, 5, 9, 13), second = _mm512_setr_epi64(2, 6, 10, 14, 3, 7, 11, 15);
  const __m512i lo = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11), hi = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
  const __m512d xy03 = _mm512_permutex2var_pd(r01, first, r23), xy47 = _mm512_permutex2var_pd(r45, first, r67);
  const __m512d zr03 = _mm512_permutex2var_pd(r01, second, r23), zr47 = _mm512_permutex2var_pd(r45, second, r67);
  return {_mm512_permutex2var_pd(xy03, lo, xy47), _mm512_permutex2var_pd(xy03, hi, xy47),
          _mm512_permutex2var_pd(zr03, lo, zr47), _mm512_permutex2var_pd(zr03, hi, zr47)};
}

void screen(const ScreenInput& in, ScreenOutput& out) {
  const Body* body = static_cast<const Body*>(in.body);
  const double inv_lx = 1.0 / in.lx, inv_lz = 1.0 / in.lz;
  for (std::size_t k = in.begin; k < in.end; k += kLanes) {
    const __mmask8 valid = in.end - k >= kLanes ? 0xFF : static_cast<__mmask8>((1u << (in.end - k)) - 1);
    const __m256i iv = _mm256_maskz_loadu_epi32(valid, in.pair_i + k);
    const __m256i jv = _mm256_maskz_loadu_epi32(valid, in.pair_j + k);
    // Lanes beyond the range read particle 0 and are dropped.
    alignas(32) std::int32_t ii[kLanes], jj[kLanes];
    _mm256_store_si256(reinterpret_cast<__m256i*>(ii), iv);
    _mm256_store_si256(reinterpret_cast<__m256i*>(jj), jv);
    const Rows a = load_rows(body, ii), b = load_rows(body, jj);
    const __m512d ar = a.r, br = b.r;
    __m512d dx = sub(a.x, b.x), dy = sub(a.y, b.y), dz = sub(a.z, b.z);
    const __mmask8 up = _mm512_cmp_pd_mask(dy, set1(in.half_ly), _CMP_GT_OQ);
    const __mmask8 down = _mm512_cmp_pd_mask(dy, set1(-in.half_ly), _CMP_LT_OQ) & static_cast<__mmask8>(~up);
    dy = _mm512_mask_sub_pd(dy, up, dy, set1(in.ly));
    dx = _mm512_mask_sub_pd(dx, up, dx, set1(in.offset));
    dy = _mm512_mask_add_pd(dy, down, dy, set1(in.ly));
    dx = _mm512_mask_add_pd(dx, down, dx, set1(in.offset));
    dx = wrap(dx, in.lx, inv_lx);
    dz = wrap(dz, in.lz, inv_lz);
    append_near_pairs(out, iv, jv, dx, dy, dz, ar, br, up, down, valid, in.h_max, in.jump);
  }
}

void values(const PairValues& p) {
  const __m512d one = set1(1.0), k6 = set1(p.k6), h_min = set1(p.h_min);
  for (std::size_t k = 0; k < p.count; k += kLanes) {
    const __mmask8 m = p.count - k >= kLanes ? 0xFF : static_cast<__mmask8>((1u << (p.count - k)) - 1);
    const __m512d dx = _mm512_maskz_loadu_pd(m, p.dx + k), dy = _mm512_maskz_loadu_pd(m, p.dy + k);
    const __m512d dz = _mm512_maskz_loadu_pd(m, p.dz + k);
    // Padding lanes: unit distance and radii (no division by zero).
    const __m512d ri = _mm512_mask_loadu_pd(one, m, p.ri + k), rj = _mm512_mask_loadu_pd(one, m, p.rj + k);
    const __m512d dist = _mm512_mask_sqrt_pd(one, m, dot3(dx, dy, dz, dx, dy, dz));
    const __m512d h = sub(sub(dist, ri), rj);
    const __m512d inv = _mm512_div_pd(one, dist);
    const __m512d nx = mul(dx, inv);
    _mm512_mask_storeu_pd(p.nx + k, m, nx);
    _mm512_mask_storeu_pd(p.ny + k, m, mul(dy, inv));
    _mm512_mask_storeu_pd(p.nz + k, m, mul(dz, inv));
    const __m512d a = _mm512_div_pd(mul(ri, rj), add(ri, rj));
    // (h < h_min ? h_min : h), as MAXPD picks its second operand unless the first is greater.
    _mm512_mask_storeu_pd(p.c + k, m, _mm512_div_pd(mul(mul(k6, a), a), _mm512_max_pd(h_min, h)));
    _mm512_mask_storeu_pd(p.shift + k, m, mul(nx, _mm512_maskz_loadu_pd(m, p.dvx + k)));
  }
}

void scale(const double* nx, const double* ny, const double* nz, const double* c, double h, double* gx, double* gy,
           double* gz, std::size_t count) {
  const __m512d hv = set1(h);
  for (std::size_t k = 0; k < count; k += kLanes) {
    const __mmask8 m = count - k >= kLanes ? 0xFF : static_cast<__mmask8>((1u << (count - k)) - 1);
    const __m512d g = _mm512_sqrt_pd(mul(hv, _mm512_maskz_loadu_pd(m, c + k)));
    _mm512_mask_storeu_pd(gx + k, m, mul(g, _mm512_maskz_loadu_pd(m, nx + k)));
    _mm512_mask_storeu_pd(gy + k, m, mul(g, _mm512_maskz_loadu_pd(m, ny + k)));
    _mm512_mask_storeu_pd(gz + k, m, mul(g, _mm512_maskz_loadu_pd(m, nz + k)));
  }
}

void pair_blocks(const double* gx, const double* gy, const double* gz, const std::int32_t* pi, const std::int32_t* pj,
                 std::size_t count, SolverPair* sp, double* blocks) {
  // A block's 8 doubles as two 4-wide vectors: (xx, xy, xz, yy) and (yz, zz, 0, 0).
  const __m256d zero = _mm256_setzero_pd();
  for (std::size_t k = 0; k < count; ++k) {
    const double x = gx[k], y = gy[k], z = gz[k];
    sp[k] = {x, y, z, pi[k], pj[k]};
    const __m256d lo = _mm256_mul_pd(_mm256_setr_pd(x, x, x, y), _mm256_setr_pd(x, y, z, y));
    const __m256d hi = _mm256_mul_pd(_mm256_setr_pd(y, z, 0, 0), _mm256_setr_pd(z, z, 0, 0));
    double* di = blocks + 8 * static_cast<std::size_t>(pi[k]);
    double* dj = blocks + 8 * static_cast<std::size_t>(pj[k]);
    _mm256_storeu_pd(di, _mm256_add_pd(_mm256_loadu_pd(di), lo));
    _mm256_storeu_pd(di + 4, _mm256_add_pd(_mm256_loadu_pd(di + 4), _mm256_blend_pd(zero, hi, 0x3)));
    _mm256_storeu_pd(dj, _mm256_add_pd(_mm256_loadu_pd(dj), lo));
    _mm256_storeu_pd(dj + 4, _mm256_add_pd(_mm256_loadu_pd(dj + 4), _mm256_blend_pd(zero, hi, 0x3)));
  }
}

// Rows (a_l, b_l, c_l, 0) of particles l = 0..7 from the lane vectors a, b, c, two particles a
// vector: out[g] = (a_2g, b_2g, c_2g, 0, a_2g+1, b_2g+1, c_2g+1, 0).
GRAINS_INLINE void columns(__m512d a, __m512d b, __m512d c, __m512d out[4]) {
  const __m512d zero = _mm512_setzero_pd();
  const __m512i lo = _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11), hi = _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15);
  const __m512i first = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11), second = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
  const __m512d ab_lo = _mm512_permutex2var_pd(a, lo, b), ab_hi = _mm512_permutex2var_pd(a, hi, b);
  const __m512d c0_lo = _mm512_permutex2var_pd(c, lo, zero), c0_hi = _mm512_permutex2var_pd(c, hi, zero);
  out[0] = _mm512_permutex2var_pd(ab_lo, first, c0_lo);
  out[1] = _mm512_permutex2var_pd(ab_lo, second, c0_lo);
  out[2] = _mm512_permutex2var_pd(ab_hi, first, c0_hi);
  out[3] = _mm512_permutex2var_pd(ab_hi, second, c0_hi);
}

void block_inverse(const double* blocks, double* inv, std::size_t stride) {
  const __m512i idx = _mm512_setr_epi64(0, 8, 16, 24, 32, 40, 48, 56);
  for (std::size_t i = 0; i < stride; i += kLanes) {
    const double* d = blocks + 8 * i;
    // Entry e of the 8 particles' blocks (stride 8 doubles).
    auto entry = [&](int e) { return _mm512_i64gather_pd(idx, d + e, 8); };
    const __m512d a = entry(0), b = entry(1), c = entry(2), e = entry(3), f = entry(4), g = entry(5);
    const __m512d c00 = sub(mul(e, g), mul(f, f)), c01 = sub(mul(c, f), mul(b, g)), c02 = sub(mul(b, f), mul(c, e));
    const __m512d c11 = sub(mul(a, g), mul(c, c)), c12 = sub(mul(b, c), mul(a, f)), c22 = sub(mul(a, e), mul(b, b));
    const __m512d inv_det = _mm512_div_pd(set1(1.0), dot3(a, b, c, c00, c01, c02));
    const __m512d m00 = mul(c00, inv_det), m01 = mul(c01, inv_det), m02 = mul(c02, inv_det);
    const __m512d m11 = mul(c11, inv_det), m12 = mul(c12, inv_det), m22 = mul(c22, inv_det);
    __m512d col[3][4];
    columns(m00, m01, m02, col[0]);
    columns(m01, m11, m12, col[1]);
    columns(m02, m12, m22, col[2]);
    double* out = inv + 24 * (i / 2);
    for (int p = 0; p < 4; ++p)
      for (int k = 0; k < 3; ++k) _mm512_storeu_pd(out + 24 * p + 8 * k, col[k][p]);
  }
}

double diagonal(const double* d, const double* z, double beta, double* v, double* out, std::size_t n) {
  const __m512d b = set1(beta);
  __m512d acc = _mm512_setzero_pd();
  for (std::size_t k = 0; k < n; k += kLanes) {
    __m512d vv = _mm512_loadu_pd(v + k);
    if (z) {
      vv = add(_mm512_loadu_pd(z + k), mul(b, vv));
      _mm512_storeu_pd(v + k, vv);
    }
    const __m512d o = mul(_mm512_loadu_pd(d + k), vv);
    _mm512_storeu_pd(out + k, o);
    acc = add(acc, mul(vv, o));
  }
  return lanes_total(acc);
}

double pairs(const SolverPair* __restrict sp, std::size_t count, const double* __restrict v, double* __restrict out) {
  // The scalar loop with each particle's (x, y, z, 0) as one 4-wide vector: the same products
  // and sums, w summed as (x + y) + z like the scalar dot product. (The unused 4th entries get
  // signed zeros, which no result reads.)
  double vav = 0;
  std::size_t cur = 0;
  const __m256d zero = _mm256_setzero_pd();
  __m256d vi = zero, acc = zero;
  bool open = false;
  for (std::size_t k = 0; k < count; ++k) {
    const SolverPair& e = sp[k];
    const std::size_t i = 4 * static_cast<std::size_t>(e.i), j = 4 * static_cast<std::size_t>(e.j);
    if (!open || i != cur) {
      if (open) _mm256_storeu_pd(out + cur, _mm256_add_pd(_mm256_loadu_pd(out + cur), acc));
      cur = i;
      open = true;
      vi = _mm256_loadu_pd(v + i);
      acc = zero;
    }
    const __m256d g = _mm256_blend_pd(zero, _mm256_loadu_pd(&e.gx), 0x7);
    const __m256d pr = _mm256_mul_pd(g, _mm256_sub_pd(vi, _mm256_loadu_pd(v + j)));
    const __m128d xy = _mm256_castpd256_pd128(pr);
    const __m128d ws = _mm_add_sd(_mm_add_sd(xy, _mm_unpackhi_pd(xy, xy)), _mm256_extractf128_pd(pr, 1));
    const double w = _mm_cvtsd_f64(ws);
    vav += w * w;
    const __m256d t = _mm256_mul_pd(_mm256_broadcastsd_pd(ws), g);
    acc = _mm256_add_pd(acc, t);
    _mm256_storeu_pd(out + j, _mm256_sub_pd(_mm256_loadu_pd(out + j), t));
  }
  if (open) _mm256_storeu_pd(out + cur, _mm256_add_pd(_mm256_loadu_pd(out + cur), acc));
  return vav;
}

void update(double alpha, const double* s, const double* q, double* x, double* r, const double* inv, double* z,
            std::size_t stride, double* rr_out, double* rz_out) {
  const __m512d al = set1(alpha);
  __m512d rr = _mm512_setzero_pd(), rz = rr;
  for (std::size_t i = 0; i < stride; i += 2) {
    // Particles i and i + 1, (x, y, z, 0) each.
    const std::size_t k = 4 * i;
    _mm512_storeu_pd(x + k, add(_mm512_loadu_pd(x + k), mul(al, _mm512_loadu_pd(s + k))));
    const __m512d rv = sub(_mm512_loadu_pd(r + k), mul(al, _mm512_loadu_pd(q + k)));
    _mm512_storeu_pd(r + k, rv);
    rr = add(rr, mul(rv, rv));
    if (!inv) continue;
    const double* m = inv + 24 * (i / 2);
    const __m512d rx = _mm512_permutex_pd(rv, 0x00), ry = _mm512_permutex_pd(rv, 0x55),
                  rzc = _mm512_permutex_pd(rv, 0xAA);
    const __m512d zv = add(add(mul(_mm512_loadu_pd(m), rx), mul(_mm512_loadu_pd(m + 8), ry)),
                           mul(_mm512_loadu_pd(m + 16), rzc));
    _mm512_storeu_pd(z + k, zv);
    rz = add(rz, mul(rv, zv));
  }
  *rr_out = lanes_total(rr);
  if (inv) *rz_out = lanes_total(rz);
}

const Kernels kAvx512{screen, values, scale, pair_blocks, block_inverse, diagonal, pairs, update};

}  // namespace

const Kernels& avx512_kernels() { return kAvx512; }

}  // namespace grains::lub
