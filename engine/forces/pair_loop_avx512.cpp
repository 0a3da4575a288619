// AVX-512 pair kernel: the Hookean contact law of hookean_contact.hpp on 8 pairs at a time.
// Compiled with -mavx512f -mavx512dq -mavx512vl -ffp-contract=off and called only when the CPU
// has those (core/simd.cpp checks). Everything here is in an anonymous namespace except the
// entry points, so no inline code compiled for AVX-512 can leak into portable callers.
//
// Two passes per block of 256 listed pairs. The screen reads only the first half of each
// record (x, y, z, r), takes the minimum image and the distance, zeroes the springs of the pairs
// apart (~40% of the list) and queues the touching ones in pair order. The contact pass then
// runs the law on full chunks of 8 queued pairs (fewer than 8 left wait for the next block).
// Data movement is the cost, so: each lane's particle record (Body: x, y, z, r, v, m in one
// cache line, the spin at the start of the next) is loaded as rows and transposed in registers;
// the springs are gathered and scattered per lane as [x y z] rows; the results are
// transposed back to one 64-byte Wrench row per particle and added in place, lane after lane
// (pairs sorted by i share rows; the in-order adds keep the scalar summation order exactly).
// Operation for operation this is the scalar kernel: same products, sums and their order, no
// FMA, so forces, torques, springs and the stress sum agree bit for bit with the scalar path.
#include <immintrin.h>

#include <cstdint>

#include "forces/pair_loop.hpp"
#include "core/avx512_ops.hpp"
#include "state/half_kick_avx512.hpp"
#include "lubrication/near_pairs_avx512.hpp"

namespace grains::pair_loop {
namespace {

// 8x8 transpose: on return c[f][l] = r_l[f].
GRAINS_INLINE void transpose8(__m512d& r0, __m512d& r1, __m512d& r2, __m512d& r3, __m512d& r4, __m512d& r5,
                              __m512d& r6, __m512d& r7) {
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d t0 = _mm512_unpacklo_pd(r0, r1), t1 = _mm512_unpackhi_pd(r0, r1);
  const __m512d t2 = _mm512_unpacklo_pd(r2, r3), t3 = _mm512_unpackhi_pd(r2, r3);
  const __m512d t4 = _mm512_unpacklo_pd(r4, r5), t5 = _mm512_unpackhi_pd(r4, r5);
  const __m512d t6 = _mm512_unpacklo_pd(r6, r7), t7 = _mm512_unpackhi_pd(r6, r7);
  const __m512d u0 = _mm512_permutex2var_pd(t0, lo, t2), u1 = _mm512_permutex2var_pd(t0, hi, t2);
  const __m512d u2 = _mm512_permutex2var_pd(t1, lo, t3), u3 = _mm512_permutex2var_pd(t1, hi, t3);
  const __m512d u4 = _mm512_permutex2var_pd(t4, lo, t6), u5 = _mm512_permutex2var_pd(t4, hi, t6);
  const __m512d u6 = _mm512_permutex2var_pd(t5, lo, t7), u7 = _mm512_permutex2var_pd(t5, hi, t7);
  r0 = _mm512_shuffle_f64x2(u0, u4, 0x44);
  r4 = _mm512_shuffle_f64x2(u0, u4, 0xEE);
  r2 = _mm512_shuffle_f64x2(u1, u5, 0x44);
  r6 = _mm512_shuffle_f64x2(u1, u5, 0xEE);
  r1 = _mm512_shuffle_f64x2(u2, u6, 0x44);
  r5 = _mm512_shuffle_f64x2(u2, u6, 0xEE);
  r3 = _mm512_shuffle_f64x2(u3, u7, 0x44);
  r7 = _mm512_shuffle_f64x2(u3, u7, 0xEE);
}

// The fields of 8 particle records.
struct Lanes {
  __m512d x, y, z, r, vx, vy, vz, m, wx, wy, wz;
};

GRAINS_INLINE Lanes load_lanes(const Body* __restrict body, const std::int32_t* idx) {
  const Body* b0 = body + idx[0];
  const Body* b1 = body + idx[1];
  const Body* b2 = body + idx[2];
  const Body* b3 = body + idx[3];
  const Body* b4 = body + idx[4];
  const Body* b5 = body + idx[5];
  const Body* b6 = body + idx[6];
  const Body* b7 = body + idx[7];
  Lanes o;
  o.x = _mm512_load_pd(&b0->x);
  o.y = _mm512_load_pd(&b1->x);
  o.z = _mm512_load_pd(&b2->x);
  o.r = _mm512_load_pd(&b3->x);
  o.vx = _mm512_load_pd(&b4->x);
  o.vy = _mm512_load_pd(&b5->x);
  o.vz = _mm512_load_pd(&b6->x);
  o.m = _mm512_load_pd(&b7->x);
  transpose8(o.x, o.y, o.z, o.r, o.vx, o.vy, o.vz, o.m);
  // Spins: [wx wy wz inv_mass] per lane; pair lanes l and l+4 in one register, then 4x4.
  const __m512d a0 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(&b0->wx)), _mm256_load_pd(&b4->wx), 1);
  const __m512d a1 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(&b1->wx)), _mm256_load_pd(&b5->wx), 1);
  const __m512d a2 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(&b2->wx)), _mm256_load_pd(&b6->wx), 1);
  const __m512d a3 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(&b3->wx)), _mm256_load_pd(&b7->wx), 1);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d p0 = _mm512_unpacklo_pd(a0, a1), p1 = _mm512_unpacklo_pd(a2, a3);
  const __m512d q0 = _mm512_unpackhi_pd(a0, a1), q1 = _mm512_unpackhi_pd(a2, a3);
  o.wx = _mm512_permutex2var_pd(p0, lo, p1);
  o.wz = _mm512_permutex2var_pd(p0, hi, p1);
  o.wy = _mm512_permutex2var_pd(q0, lo, q1);
  return o;
}

// 8 consecutive Vec3 springs <-> three component vectors.
GRAINS_INLINE void load_history(const Vec3* h, __m512d& hx, __m512d& hy, __m512d& hz) {
  const double* p = &h->x;
  const __m512d h0 = _mm512_loadu_pd(p), h1 = _mm512_loadu_pd(p + 8), h2 = _mm512_loadu_pd(p + 16);
  hx = _mm512_permutex2var_pd(_mm512_permutex2var_pd(h0, _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0), h1),
                              _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13), h2);
  hy = _mm512_permutex2var_pd(_mm512_permutex2var_pd(h0, _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0), h1),
                              _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14), h2);
  hz = _mm512_permutex2var_pd(_mm512_permutex2var_pd(h0, _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0), h1),
                              _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15), h2);
}

GRAINS_INLINE void store_history(Vec3* h, __m512d hx, __m512d hy, __m512d hz) {
  double* p = &h->x;
  const __m512d o0 = _mm512_permutex2var_pd(_mm512_permutex2var_pd(hx, _mm512_setr_epi64(0, 8, 0, 1, 9, 0, 2, 10), hy),
                                            _mm512_setr_epi64(0, 1, 8, 3, 4, 9, 6, 7), hz);
  const __m512d o1 = _mm512_permutex2var_pd(_mm512_permutex2var_pd(hx, _mm512_setr_epi64(0, 3, 11, 0, 4, 12, 0, 5), hy),
                                            _mm512_setr_epi64(10, 1, 2, 11, 4, 5, 12, 7), hz);
  const __m512d o2 = _mm512_permutex2var_pd(_mm512_permutex2var_pd(hx, _mm512_setr_epi64(13, 0, 6, 14, 0, 7, 15, 0), hy),
                                            _mm512_setr_epi64(0, 13, 2, 3, 14, 5, 6, 15), hz);
  _mm512_storeu_pd(p, o0);
  _mm512_storeu_pd(p + 8, o1);
  _mm512_storeu_pd(p + 16, o2);
}

GRAINS_INLINE __m512d round_nearest(__m512d v) {
  const __m512d magic = set1(6755399441055744.0);  // as pair_loop::round_nearest
  return sub(add(v, magic), magic);
}

GRAINS_INLINE void add_row(Wrench* __restrict w, __m512d row) {
  double* p = &w->fx;
  _mm512_store_pd(p, add(_mm512_load_pd(p), row));
}

// The positions and radii of 8 particle records: [x y z r] of lanes l and l+4 in one register,
// then 4x4 (as the spins in load_lanes).
struct Positions {
  __m512d x, y, z, r;
};

GRAINS_INLINE Positions load_positions(const Body* __restrict body, const std::int32_t* idx) {
  __m512d p[4];
  for (int l = 0; l < 4; ++l)
    p[l] = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(&body[idx[l]].x)), _mm256_load_pd(&body[idx[l + 4]].x), 1);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d u0 = _mm512_unpacklo_pd(p[0], p[1]), u1 = _mm512_unpacklo_pd(p[2], p[3]);
  const __m512d v0 = _mm512_unpackhi_pd(p[0], p[1]), v1 = _mm512_unpackhi_pd(p[2], p[3]);
  return {_mm512_permutex2var_pd(u0, lo, u1), _mm512_permutex2var_pd(v0, lo, v1), _mm512_permutex2var_pd(u0, hi, u1),
          _mm512_permutex2var_pd(v0, hi, v1)};
}

// The springs of 8 pairs anywhere in the list <-> three component vectors.
GRAINS_INLINE void gather_history(const Vec3* h, const std::int32_t* k, __m512d& hx, __m512d& hy, __m512d& hz) {
  __m512d a[4];
  for (int l = 0; l < 4; ++l)
    a[l] = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_maskz_loadu_pd(0x7, &h[k[l]].x)),
                              _mm256_maskz_loadu_pd(0x7, &h[k[l + 4]].x), 1);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d p0 = _mm512_unpacklo_pd(a[0], a[1]), p1 = _mm512_unpacklo_pd(a[2], a[3]);
  const __m512d q0 = _mm512_unpackhi_pd(a[0], a[1]), q1 = _mm512_unpackhi_pd(a[2], a[3]);
  hx = _mm512_permutex2var_pd(p0, lo, p1);
  hz = _mm512_permutex2var_pd(p0, hi, p1);
  hy = _mm512_permutex2var_pd(q0, lo, q1);
}

GRAINS_INLINE void scatter_history(Vec3* h, const std::int32_t* k, __mmask8 valid, __m512d hx, __m512d hy, __m512d hz) {
  const __m512d zero = _mm512_setzero_pd();
  const __m512d t0 = _mm512_unpacklo_pd(hx, hy), t1 = _mm512_unpackhi_pd(hx, hy);  // [x0 y0 x2 y2 ..], [x1 y1 ..]
  const __m512d t2 = _mm512_unpacklo_pd(hz, zero), t3 = _mm512_unpackhi_pd(hz, zero);
  const __m512i first = _mm512_setr_epi64(0, 1, 8, 9, 2, 3, 10, 11), second = _mm512_setr_epi64(4, 5, 12, 13, 6, 7, 14, 15);
  const __m512d e[4] = {_mm512_permutex2var_pd(t0, first, t2),    // lanes 0, 2
                        _mm512_permutex2var_pd(t1, first, t3),    // lanes 1, 3
                        _mm512_permutex2var_pd(t0, second, t2),   // lanes 4, 6
                        _mm512_permutex2var_pd(t1, second, t3)};  // lanes 5, 7
  for (int l = 0; l < 8; ++l) {
    const __m512d v = e[(l & 1) + 2 * (l >> 2)];
    const __m256d row = (l & 2) ? _mm512_extractf64x4_pd(v, 1) : _mm512_castpd512_pd256(v);
    _mm256_mask_storeu_pd(&h[k[l]].x, static_cast<__mmask8>(((valid >> l) & 1) * 0x7), row);
  }
}

// Bit l of an 8-bit mask spread to bits 3l, 3l+1, 3l+2: the doubles of 8 consecutive Vec3.
struct Spread3 {
  std::uint32_t m[256];
  constexpr Spread3() : m() {
    for (unsigned b = 0; b < 256; ++b)
      for (unsigned l = 0; l < 8; ++l)
        if (b >> l & 1) m[b] |= 0x7u << (3 * l);
  }
};
constexpr Spread3 kSpread3{};

// Loop constants.
struct Consts {
  __m512d ly, half_ly, neg_half_ly, off, jump, lx, lz, inv_lx, inv_lz;
  __m512d kn, alpha, tdamp, mu, dt, neg_kt, neg_inv_kt, one, zero, sign;
};

// What the lanes carry from one chunk to the next (the thread's partial results).
struct Carry {
  double vir[9];
  long contacts = 0;
  __m512d best, best_overlap;
  __m512i best_k, nan_k;
  __mmask8 nan_seen = 0;
};

// Screening: ~40% of the listed pairs are not in contact. A cheap first pass over each block of
// the list computes only the distance (first half of the records, the same operations as the
// contact kernel), resets the springs of the pairs that do not touch, and queues the others in
// pair order; the contact kernel then runs on full chunks of 8 touching pairs.
constexpr int kBlock = 256;  // listed pairs screened at a time
struct Queue {
  // Up to 7 carried over, a block, and a chunk of padding.
  static constexpr int kCapacity = 8 + kBlock + 8;
  alignas(64) std::int32_t i[kCapacity], j[kCapacity], dest[kCapacity], k[kCapacity];
  int count = 0;
};

// Minimum image of x_i - x_j (LeesEdwardsBox::minimum_image, as in the scalar kernel); the
// masks say which lanes crossed y up and down (the velocity needs the same correction).
GRAINS_INLINE void image(const Consts& C, __m512d& dx, __m512d& dy, __m512d& dz, __mmask8& up, __mmask8& down) {
  up = _mm512_cmp_pd_mask(dy, C.half_ly, _CMP_GT_OQ);
  down = _mm512_cmp_pd_mask(dy, C.neg_half_ly, _CMP_LT_OQ) & static_cast<__mmask8>(~up);
  dy = _mm512_mask_sub_pd(dy, up, dy, C.ly);
  dx = _mm512_mask_sub_pd(dx, up, dx, C.off);
  dy = _mm512_mask_add_pd(dy, down, dy, C.ly);
  dx = _mm512_mask_add_pd(dx, down, dx, C.off);
  dx = sub(dx, mul(C.lx, round_nearest(mul(dx, C.inv_lx))));
  dz = sub(dz, mul(C.lz, round_nearest(mul(dz, C.inv_lz))));
}

// Not (r2 >= (r_i + r_j)^2): a NaN distance counts as a contact, as in the scalar kernel.
GRAINS_INLINE __mmask8 touching(__m512d dx, __m512d dy, __m512d dz, __m512d sum_r) {
  const __m512d r2 = add(add(mul(dx, dx), mul(dy, dy)), mul(dz, dz));
  return _mm512_cmp_pd_mask(r2, mul(sum_r, sum_r), _CMP_NGE_UQ);
}

// Screens listed pairs [k0, k0 + 8) (lanes in `valid`) into the queue; with kNear, also appends
// those within R.near_h_max of contact to R.near (the lubrication screen's selection and values,
// operation for operation: the same minimum image, distance, radii and velocity shift).
template <bool kSpill, bool kNear>
GRAINS_INLINE void screen(const Consts& C, const Range& R, std::size_t k0, __mmask8 valid, Queue& q) {
  const Body* __restrict body = R.body;
  if (R.prefetch != 0 && k0 + 8 + R.prefetch <= R.end) {
    // Large systems: the partners' records and accumulator rows some chunks ahead are not in
    // cache (sorted, they are near in index but first touched in no order a prefetcher sees).
    const std::int32_t* pj = R.pair_j + k0 + R.prefetch;
    const std::int32_t* dj = (kSpill ? R.dest_j : R.pair_j) + k0 + R.prefetch;
    for (int l = 0; l < 8; ++l) {
      const char* p = reinterpret_cast<const char*>(body + pj[l]);
      _mm_prefetch(p, _MM_HINT_T0);
      _mm_prefetch(p + 64, _MM_HINT_T0);
      __builtin_prefetch(R.wrench + dj[l], 1, 3);
    }
  }
  // Lanes beyond the range read particle 0 and are dropped.
  alignas(32) std::int32_t ii[8], jj[8];
  const __m256i iv = _mm256_maskz_loadu_epi32(valid, R.pair_i + k0);
  const __m256i jv = _mm256_maskz_loadu_epi32(valid, R.pair_j + k0);
  _mm256_store_si256(reinterpret_cast<__m256i*>(ii), iv);
  _mm256_store_si256(reinterpret_cast<__m256i*>(jj), jv);
  // Full chunks take the record indices straight from the list (no trip through the stack).
  const bool full = valid == 0xFF;
  const Positions a = load_positions(body, full ? R.pair_i + k0 : ii), b = load_positions(body, full ? R.pair_j + k0 : jj);
  __m512d dx = sub(a.x, b.x), dy = sub(a.y, b.y), dz = sub(a.z, b.z);
  __mmask8 up, down;
  image(C, dx, dy, dz, up, down);
  const __mmask8 touch = touching(dx, dy, dz, add(a.r, b.r)) & valid;
  if constexpr (kNear)
    lub::append_near_pairs(*R.near, iv, jv, dx, dy, dz, a.r, b.r, up, down, valid, R.near_h_max,
                           _mm512_cvtsd_f64(C.jump));
  const __m256i kv = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(k0)), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  const int at = q.count;
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.i + at), _mm256_maskz_compress_epi32(touch, iv));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.j + at), _mm256_maskz_compress_epi32(touch, jv));
  if constexpr (kSpill) {
    const __m256i dv = _mm256_maskz_loadu_epi32(valid, R.dest_j + k0);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.dest + at), _mm256_maskz_compress_epi32(touch, dv));
  }
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.k + at), _mm256_maskz_compress_epi32(touch, kv));
  q.count = at + __builtin_popcount(touch);
  // Pairs not in contact lose their spring.
  const __mmask8 apart = valid & static_cast<__mmask8>(~touch);
  if (apart) {
    const std::uint32_t m = kSpread3.m[apart];
    double* h = &R.history[k0].x;
    _mm512_mask_storeu_pd(h, static_cast<__mmask8>(m), C.zero);
    _mm512_mask_storeu_pd(h + 8, static_cast<__mmask8>(m >> 8), C.zero);
    _mm512_mask_storeu_pd(h + 16, static_cast<__mmask8>(m >> 16), C.zero);
  }
}

// The contact law on 8 queued pairs from q[at] (lanes in `valid`; the others repeat a valid
// pair and exert nothing).
template <bool kStress, bool kSpill>
GRAINS_INLINE void contacts(const Consts& C, const Range& R, const Queue& q, int at, __mmask8 valid, Carry& S) {
  const Body* __restrict body = R.body;
  Wrench* __restrict wrench = R.wrench;
  const std::int32_t* ii = q.i + at;
  const std::int32_t* jj = q.j + at;
  const std::int32_t* kk = q.k + at;
  const std::int32_t* dj = (kSpill ? q.dest : q.j) + at;
  const __mmask8 touch = valid;
  const Lanes a = load_lanes(body, ii), b = load_lanes(body, jj);
  __m512d hx, hy, hz;
  gather_history(R.history, kk, hx, hy, hz);

  // Separation and relative velocity, Lees-Edwards minimum image.
  __m512d dx = sub(a.x, b.x), dy = sub(a.y, b.y), dz = sub(a.z, b.z);
  __m512d dvx = sub(a.vx, b.vx);
  const __m512d dvy = sub(a.vy, b.vy), dvz = sub(a.vz, b.vz);
  __mmask8 up, down;
  image(C, dx, dy, dz, up, down);
  dvx = _mm512_mask_sub_pd(dvx, up, dvx, C.jump);
  dvx = _mm512_mask_add_pd(dvx, down, dvx, C.jump);
  const __m512d r2 = add(add(mul(dx, dx), mul(dy, dy)), mul(dz, dz));
  const __m512d sum_r = add(a.r, b.r);

  // Normal force: spring and per-pair dashpot.
  const __m512d dist = _mm512_sqrt_pd(r2);
  const __m512d meff = _mm512_div_pd(mul(a.m, b.m), add(a.m, b.m));
  const __m512d inv_dist = _mm512_div_pd(C.one, dist);
  const __m512d nx = mul(dx, inv_dist), ny = mul(dy, inv_dist), nz = mul(dz, inv_dist);
  const __m512d eta_n = mul(C.alpha, _mm512_sqrt_pd(mul(meff, C.kn)));
  const __m512d delta = sub(sum_r, dist);
  const __m512d vn = add(add(mul(dvx, nx), mul(dvy, ny)), mul(dvz, nz));
  const __m512d eta_t = mul(C.tdamp, eta_n);
  const __m512d fn = sub(mul(C.kn, delta), mul(eta_n, vn));

  // Tangential slip of the contact points: v_ij - v_n n - (r_i w_i + r_j w_j) x n.
  const __m512d sx = add(mul(a.r, a.wx), mul(b.r, b.wx));
  const __m512d sy = add(mul(a.r, a.wy), mul(b.r, b.wy));
  const __m512d sz = add(mul(a.r, a.wz), mul(b.r, b.wz));
  const __m512d vtx = sub(sub(dvx, mul(vn, nx)), sub(mul(sy, nz), mul(sz, ny)));
  const __m512d vty = sub(sub(dvy, mul(vn, ny)), sub(mul(sz, nx), mul(sx, nz)));
  const __m512d vtz = sub(sub(dvz, mul(vn, nz)), sub(mul(sx, ny), mul(sy, nx)));

  // Spring: project onto the tangent plane, accumulate the slip; Coulomb cap.
  const __m512d hn = add(add(mul(hx, nx), mul(hy, ny)), mul(hz, nz));
  hx = add(sub(hx, mul(hn, nx)), mul(C.dt, vtx));
  hy = add(sub(hy, mul(hn, ny)), mul(C.dt, vty));
  hz = add(sub(hz, mul(hn, nz)), mul(C.dt, vtz));
  __m512d ftx = sub(mul(C.neg_kt, hx), mul(eta_t, vtx));
  __m512d fty = sub(mul(C.neg_kt, hy), mul(eta_t, vty));
  __m512d ftz = sub(mul(C.neg_kt, hz), mul(eta_t, vtz));
  const __m512d ft2 = add(add(mul(ftx, ftx), mul(fty, fty)), mul(ftz, ftz));
  const __m512d fcrit = mul(C.mu, _mm512_andnot_pd(C.sign, fn));
  const __mmask8 slide = _mm512_cmp_pd_mask(ft2, mul(fcrit, fcrit), _CMP_GT_OQ) & touch;
  if (slide) {
    // Sliding: |F_t| = mu |F_n|, and the spring that force implies.
    const __m512d scale = _mm512_div_pd(fcrit, _mm512_sqrt_pd(ft2));
    ftx = _mm512_mask_mul_pd(ftx, slide, ftx, scale);
    fty = _mm512_mask_mul_pd(fty, slide, fty, scale);
    ftz = _mm512_mask_mul_pd(ftz, slide, ftz, scale);
    hx = _mm512_mask_mov_pd(hx, slide, mul(C.neg_inv_kt, add(ftx, mul(eta_t, vtx))));
    hy = _mm512_mask_mov_pd(hy, slide, mul(C.neg_inv_kt, add(fty, mul(eta_t, vty))));
    hz = _mm512_mask_mov_pd(hz, slide, mul(C.neg_inv_kt, add(ftz, mul(eta_t, vtz))));
  }
  scatter_history(R.history, kk, valid, hx, hy, hz);

  // Force F = F_n n + F_t on i; torques -r n x F_t on i and on j.
  __m512d fx = _mm512_maskz_mov_pd(touch, add(mul(fn, nx), ftx));
  __m512d fy = _mm512_maskz_mov_pd(touch, add(mul(fn, ny), fty));
  __m512d fz = _mm512_maskz_mov_pd(touch, add(mul(fn, nz), ftz));
  const __m512d cx = sub(mul(ny, ftz), mul(nz, fty));
  const __m512d cy = sub(mul(nz, ftx), mul(nx, ftz));
  const __m512d cz = sub(mul(nx, fty), mul(ny, ftx));
  const __m512d neg_ri = _mm512_xor_pd(a.r, C.sign), neg_rj = _mm512_xor_pd(b.r, C.sign);
  __m512d tix = _mm512_maskz_mov_pd(touch, mul(neg_ri, cx));
  __m512d tiy = _mm512_maskz_mov_pd(touch, mul(neg_ri, cy));
  __m512d tiz = _mm512_maskz_mov_pd(touch, mul(neg_ri, cz));
  __m512d tjx = _mm512_maskz_mov_pd(touch, mul(neg_rj, cx));
  __m512d tjy = _mm512_maskz_mov_pd(touch, mul(neg_rj, cy));
  __m512d tjz = _mm512_maskz_mov_pd(touch, mul(neg_rj, cz));

  // Overlap diagnosis: largest delta / min(r_i, r_j), and the first NaN.
  {
    const __m512d ratio = _mm512_div_pd(delta, _mm512_min_pd(a.r, b.r));
    const __m512i kv = _mm512_cvtepi32_epi64(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(kk)));
    const __mmask8 better = _mm512_cmp_pd_mask(ratio, S.best, _CMP_GT_OQ) & touch;
    S.best = _mm512_mask_mov_pd(S.best, better, ratio);
    S.best_overlap = _mm512_mask_mov_pd(S.best_overlap, better, delta);
    S.best_k = _mm512_mask_mov_epi64(S.best_k, better, kv);
    const __mmask8 nan = _mm512_cmp_pd_mask(ratio, ratio, _CMP_UNORD_Q) & touch & static_cast<__mmask8>(~S.nan_seen);
    S.nan_k = _mm512_mask_mov_epi64(S.nan_k, nan, kv);
    S.nan_seen |= nan;
  }

  if constexpr (kStress) {
    // Products in the vector, sums in pair order: the stress is the scalar path's, bit for bit
    // (a fixed-stress controller feeds it back every step).
    alignas(64) double prod[9][8];
    const __m512d d[3] = {dx, dy, dz}, f[3] = {fx, fy, fz};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) _mm512_store_pd(prod[3 * r + c], mul(d[r], f[c]));
    // All 8 lanes, in order and without branches: an idle lane adds a zero product, which
    // changes no sum (the sums start at +0, so they never are -0; its separation is finite).
    for (int l = 0; l < 8; ++l)
      for (int c = 0; c < 9; ++c) S.vir[c] += prod[c][l];
    S.contacts += __builtin_popcount(touch);
  }

  // Rows [F, 0, T_i, 0] for i and [-F, 0, T_j, 0] for j, added in pair order (x + (-F) is
  // x - F exactly; the zeros of idle lanes add nothing).
  __m512d gx = _mm512_xor_pd(fx, C.sign), gy = _mm512_xor_pd(fy, C.sign), gz = _mm512_xor_pd(fz, C.sign);
  __m512d zi = C.zero, zi2 = C.zero, zj = C.zero, zj2 = C.zero;
  transpose8(fx, fy, fz, zi, tix, tiy, tiz, zi2);
  transpose8(gx, gy, gz, zj, tjx, tjy, tjz, zj2);
  add_row(wrench + ii[0], fx);
  add_row(wrench + dj[0], gx);
  add_row(wrench + ii[1], fy);
  add_row(wrench + dj[1], gy);
  add_row(wrench + ii[2], fz);
  add_row(wrench + dj[2], gz);
  add_row(wrench + ii[3], zi);
  add_row(wrench + dj[3], zj);
  add_row(wrench + ii[4], tix);
  add_row(wrench + dj[4], tjx);
  add_row(wrench + ii[5], tiy);
  add_row(wrench + dj[5], tjy);
  add_row(wrench + ii[6], tiz);
  add_row(wrench + dj[6], tjz);
  add_row(wrench + ii[7], zi2);
  add_row(wrench + dj[7], zj2);
}

template <bool kStress, bool kSpill, bool kNear = false>
std::size_t run(const Params& P, const Range& R, Accum& A) {
  Consts C;
  C.ly = set1(P.ly);
  C.half_ly = set1(P.half_ly);
  C.neg_half_ly = set1(-P.half_ly);
  C.off = set1(P.offset);
  C.jump = set1(P.jump);
  C.lx = set1(P.lx);
  C.lz = set1(P.lz);
  C.inv_lx = set1(P.inv_lx);
  C.inv_lz = set1(P.inv_lz);
  C.kn = set1(P.kn);
  C.alpha = set1(P.damping_coeff);
  C.tdamp = set1(P.tangential_damping);
  C.mu = set1(P.friction);
  C.dt = set1(P.dt);
  C.neg_kt = set1(P.neg_kt);
  C.neg_inv_kt = set1(P.neg_inv_kt);
  C.one = set1(1.0);
  C.zero = _mm512_setzero_pd();
  C.sign = set1(-0.0);

  Carry S;
  for (int c = 0; c < 9; ++c) S.vir[c] = A.virial[c];
  S.best = C.zero;
  S.best_overlap = C.zero;
  S.best_k = _mm512_set1_epi64(-1);
  S.nan_k = _mm512_set1_epi64(-1);

  Queue q;
  for (std::size_t k = R.begin; k < R.end;) {
    const std::size_t block_end = R.end - k > kBlock ? k + kBlock : R.end;  // (no std::min: see above)
    for (; k + 8 <= block_end; k += 8) screen<kSpill, kNear>(C, R, k, 0xFF, q);
    if (k < block_end) {
      screen<kSpill, kNear>(C, R, k, static_cast<__mmask8>((1u << (block_end - k)) - 1), q);
      k = block_end;
    }
    int at = 0;
    for (; at + 8 <= q.count; at += 8) contacts<kStress, kSpill>(C, R, q, at, 0xFF, S);
    const int left = q.count - at;  // < 8: carried to the next block
    for (int l = 0; l < left; ++l) {
      q.i[l] = q.i[at + l];
      q.j[l] = q.j[at + l];
      q.dest[l] = q.dest[at + l];
      q.k[l] = q.k[at + l];
    }
    q.count = left;
  }
  if (q.count > 0) {
    // The last touching pairs: pad the chunk with copies of the last one.
    for (int l = q.count; l < 8; ++l) {
      q.i[l] = q.i[q.count - 1];
      q.j[l] = q.j[q.count - 1];
      q.dest[l] = q.dest[q.count - 1];
      q.k[l] = q.k[q.count - 1];
    }
    contacts<kStress, kSpill>(C, R, q, 0, static_cast<__mmask8>((1u << q.count) - 1), S);
  }
  const std::size_t k = R.end;

  // Fold the lanes into the thread's totals (pair order: lower k wins ties).
  if constexpr (kStress) {
    for (int c = 0; c < 9; ++c) A.virial[c] = S.vir[c];
    A.contacts += S.contacts;
  }
  alignas(64) double bv[8], bo[8];
  alignas(64) long long bk[8], nk[8];
  _mm512_store_pd(bv, S.best);
  _mm512_store_pd(bo, S.best_overlap);
  _mm512_store_si512(bk, S.best_k);
  _mm512_store_si512(nk, S.nan_k);
  for (int l = 0; l < 8; ++l) {
    if (bk[l] >= 0 && (bv[l] > A.max_ratio || (bv[l] == A.max_ratio && (A.worst_k < 0 || bk[l] < A.worst_k)))) {
      A.max_ratio = bv[l];
      A.worst_overlap = bo[l];
      A.worst_k = bk[l];
    }
    if (nk[l] >= 0 && (A.nan_k < 0 || nk[l] < A.nan_k)) A.nan_k = nk[l];
  }
  return k;
}

}  // namespace

void avx512_write_out(Wrench* w, Vec3* force, Vec3* torque, Body* body, HalfKicks kicks, std::int32_t lo,
                      std::int32_t hi) {
  const __m512d zero = _mm512_setzero_pd();
  if (kicks.times == 0) {
    for (std::int32_t m = lo; m < hi; ++m) {
      const __m512d row = _mm512_load_pd(&w[m].fx);  // [F 0 T 0]
      _mm256_mask_storeu_pd(&force[m].x, 0x7, _mm512_castpd512_pd256(row));
      _mm256_mask_storeu_pd(&torque[m].x, 0x7, _mm512_extractf64x4_pd(row, 1));
      _mm512_store_pd(&w[m].fx, zero);
    }
    return;
  }
  // The epilogue: the half kicks, one particle per register (state/half_kick_avx512.hpp).
  const __m512d h = _mm512_set1_pd(kicks.h);
  for (std::int32_t m = lo; m < hi; ++m) {
    const __m512d row = _mm512_load_pd(&w[m].fx);  // [F 0 T 0]
    _mm256_mask_storeu_pd(&force[m].x, 0x7, _mm512_castpd512_pd256(row));
    _mm256_mask_storeu_pd(&torque[m].x, 0x7, _mm512_extractf64x4_pd(row, 1));
    _mm512_store_pd(&w[m].fx, zero);
    double* rec = &body[m].x;
    __m512d r0 = _mm512_load_pd(rec), r1 = _mm512_load_pd(rec + 8);
    avx512_kick_rows(h, _mm512_shuffle_f64x2(row, row, 0x4E), r0, r1, kicks.times);  // [T 0 | F 0]
    _mm512_store_pd(rec, r0);
    _mm512_store_pd(rec + 8, r1);
  }
}

std::size_t avx512_forces(const Params& p, const Range& r, Accum& a) { return run<false, false>(p, r, a); }
std::size_t avx512_forces_stress(const Params& p, const Range& r, Accum& a) { return run<true, false>(p, r, a); }
std::size_t avx512_forces_spill(const Params& p, const Range& r, Accum& a) { return run<false, true>(p, r, a); }
std::size_t avx512_forces_spill_stress(const Params& p, const Range& r, Accum& a) { return run<true, true>(p, r, a); }
std::size_t avx512_forces_near(const Params& p, const Range& r, Accum& a) { return run<false, false, true>(p, r, a); }
std::size_t avx512_forces_stress_near(const Params& p, const Range& r, Accum& a) { return run<true, false, true>(p, r, a); }

}  // namespace grains::pair_loop
