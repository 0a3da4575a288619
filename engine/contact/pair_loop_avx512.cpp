// AVX-512 pair kernel: the Hookean contact law of hookean_contact.hpp on 8 pairs at a time.
// Compiled with -mavx512f -mavx512dq -mavx512vl -ffp-contract=off and called only when the CPU
// has those (ContactForces checks). Everything here is in an anonymous namespace except the
// four entry points, so no inline code compiled for AVX-512 can leak into portable callers.
//
// Data movement is the cost, so: each lane's particle record (Body: x, y, z, r, v, m in one
// cache line, the spin at the start of the next) is loaded as rows and transposed in registers;
// the 8 springs are one contiguous 192-byte block, de-interleaved with permutes; the results are
// transposed back to one 64-byte Wrench row per particle and added in place, lane after lane
// (pairs sorted by i share rows; the in-order adds keep the scalar summation order exactly).
// Operation for operation this is the scalar kernel: same products, sums and their order, no
// FMA, so forces, torques, springs and the stress sum agree bit for bit with the scalar path.
#include <immintrin.h>

#include "contact/pair_loop.hpp"

namespace grains::pair_loop {
namespace {

#define GRAINS_INLINE inline __attribute__((always_inline))

GRAINS_INLINE __m512d add(__m512d a, __m512d b) { return _mm512_add_pd(a, b); }
GRAINS_INLINE __m512d sub(__m512d a, __m512d b) { return _mm512_sub_pd(a, b); }
GRAINS_INLINE __m512d mul(__m512d a, __m512d b) { return _mm512_mul_pd(a, b); }
GRAINS_INLINE __m512d set1(double v) { return _mm512_set1_pd(v); }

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

// U chunks of 8 pairs from k0, every statement applied to the U chunks in turn: the chunks are
// independent until the scatter, so interleaving them in program order lets the core overlap
// their long dependency chains (sqrt, division, sqrt, division per contact).
template <int U, bool kStress, bool kSpill>
GRAINS_INLINE void chunks(const Consts& C, const Range& R, std::size_t k0, Carry& S) {
  const Body* __restrict body = R.body;
  Wrench* __restrict wrench = R.wrench;
  if (R.prefetch != 0 && k0 + 8 * U + R.prefetch <= R.end) {
    // Large systems: the partners' records and accumulator rows some chunks ahead are not in
    // cache (sorted, they are near in index but first touched in no order a prefetcher sees).
    const std::int32_t* pj = R.pair_j + k0 + R.prefetch;
    const std::int32_t* dj = (kSpill ? R.dest_j : R.pair_j) + k0 + R.prefetch;
    for (int l = 0; l < 8 * U; ++l) {
      const char* q = reinterpret_cast<const char*>(body + pj[l]);
      _mm_prefetch(q, _MM_HINT_T0);
      _mm_prefetch(q + 64, _MM_HINT_T0);
      __builtin_prefetch(wrench + dj[l], 1, 3);
    }
  }
  Lanes a[U], b[U];
  for (int u = 0; u < U; ++u) {
    a[u] = load_lanes(body, R.pair_i + k0 + 8 * u);
    b[u] = load_lanes(body, R.pair_j + k0 + 8 * u);
  }
  __m512d hx[U], hy[U], hz[U];
  for (int u = 0; u < U; ++u) load_history(R.history + k0 + 8 * u, hx[u], hy[u], hz[u]);

  // Separation and relative velocity, Lees-Edwards minimum image.
  __m512d dx[U], dy[U], dz[U], dvx[U], dvy[U], dvz[U];
  for (int u = 0; u < U; ++u) {
    dx[u] = sub(a[u].x, b[u].x);
    dy[u] = sub(a[u].y, b[u].y);
    dz[u] = sub(a[u].z, b[u].z);
    dvx[u] = sub(a[u].vx, b[u].vx);
    dvy[u] = sub(a[u].vy, b[u].vy);
    dvz[u] = sub(a[u].vz, b[u].vz);
  }
  for (int u = 0; u < U; ++u) {
    const __mmask8 up = _mm512_cmp_pd_mask(dy[u], C.half_ly, _CMP_GT_OQ);
    const __mmask8 down = _mm512_cmp_pd_mask(dy[u], C.neg_half_ly, _CMP_LT_OQ) & static_cast<__mmask8>(~up);
    dy[u] = _mm512_mask_sub_pd(dy[u], up, dy[u], C.ly);
    dx[u] = _mm512_mask_sub_pd(dx[u], up, dx[u], C.off);
    dvx[u] = _mm512_mask_sub_pd(dvx[u], up, dvx[u], C.jump);
    dy[u] = _mm512_mask_add_pd(dy[u], down, dy[u], C.ly);
    dx[u] = _mm512_mask_add_pd(dx[u], down, dx[u], C.off);
    dvx[u] = _mm512_mask_add_pd(dvx[u], down, dvx[u], C.jump);
  }
  for (int u = 0; u < U; ++u) {
    dx[u] = sub(dx[u], mul(C.lx, round_nearest(mul(dx[u], C.inv_lx))));
    dz[u] = sub(dz[u], mul(C.lz, round_nearest(mul(dz[u], C.inv_lz))));
  }
  __m512d r2[U], sum_r[U];
  __mmask8 touch[U];
  for (int u = 0; u < U; ++u) {
    r2[u] = add(add(mul(dx[u], dx[u]), mul(dy[u], dy[u])), mul(dz[u], dz[u]));
    sum_r[u] = add(a[u].r, b[u].r);
    // Not (r2 >= sum_r^2): a NaN distance counts as a contact, as in the scalar kernel.
    touch[u] = _mm512_cmp_pd_mask(r2[u], mul(sum_r[u], sum_r[u]), _CMP_NGE_UQ);
  }
  if constexpr (U == 1)
    if (touch[0] == 0) {  // no contact among the 8: springs reset, nothing to add
      store_history(R.history + k0, C.zero, C.zero, C.zero);
      return;
    }

  // Normal force: spring and per-pair dashpot.
  __m512d dist[U], nx[U], ny[U], nz[U], delta[U], vn[U], eta_t[U], fn[U];
  for (int u = 0; u < U; ++u) dist[u] = _mm512_sqrt_pd(r2[u]);
  __m512d meff[U];
  for (int u = 0; u < U; ++u) meff[u] = _mm512_div_pd(mul(a[u].m, b[u].m), add(a[u].m, b[u].m));
  for (int u = 0; u < U; ++u) {
    const __m512d inv_dist = _mm512_div_pd(C.one, dist[u]);
    nx[u] = mul(dx[u], inv_dist);
    ny[u] = mul(dy[u], inv_dist);
    nz[u] = mul(dz[u], inv_dist);
  }
  __m512d eta_n[U];
  for (int u = 0; u < U; ++u) eta_n[u] = mul(C.alpha, _mm512_sqrt_pd(mul(meff[u], C.kn)));
  for (int u = 0; u < U; ++u) {
    delta[u] = sub(sum_r[u], dist[u]);
    vn[u] = add(add(mul(dvx[u], nx[u]), mul(dvy[u], ny[u])), mul(dvz[u], nz[u]));
    eta_t[u] = mul(C.tdamp, eta_n[u]);
    fn[u] = sub(mul(C.kn, delta[u]), mul(eta_n[u], vn[u]));
  }

  // Tangential slip of the contact points: v_ij - v_n n - (r_i w_i + r_j w_j) x n.
  __m512d vtx[U], vty[U], vtz[U];
  for (int u = 0; u < U; ++u) {
    const __m512d sx = add(mul(a[u].r, a[u].wx), mul(b[u].r, b[u].wx));
    const __m512d sy = add(mul(a[u].r, a[u].wy), mul(b[u].r, b[u].wy));
    const __m512d sz = add(mul(a[u].r, a[u].wz), mul(b[u].r, b[u].wz));
    vtx[u] = sub(sub(dvx[u], mul(vn[u], nx[u])), sub(mul(sy, nz[u]), mul(sz, ny[u])));
    vty[u] = sub(sub(dvy[u], mul(vn[u], ny[u])), sub(mul(sz, nx[u]), mul(sx, nz[u])));
    vtz[u] = sub(sub(dvz[u], mul(vn[u], nz[u])), sub(mul(sx, ny[u]), mul(sy, nx[u])));
  }

  // Spring: project onto the tangent plane, accumulate the slip; Coulomb cap.
  __m512d ftx[U], fty[U], ftz[U], ft2[U], fcrit[U];
  __mmask8 slide[U];
  unsigned any_slide = 0;
  for (int u = 0; u < U; ++u) {
    const __m512d hn = add(add(mul(hx[u], nx[u]), mul(hy[u], ny[u])), mul(hz[u], nz[u]));
    hx[u] = add(sub(hx[u], mul(hn, nx[u])), mul(C.dt, vtx[u]));
    hy[u] = add(sub(hy[u], mul(hn, ny[u])), mul(C.dt, vty[u]));
    hz[u] = add(sub(hz[u], mul(hn, nz[u])), mul(C.dt, vtz[u]));
    ftx[u] = sub(mul(C.neg_kt, hx[u]), mul(eta_t[u], vtx[u]));
    fty[u] = sub(mul(C.neg_kt, hy[u]), mul(eta_t[u], vty[u]));
    ftz[u] = sub(mul(C.neg_kt, hz[u]), mul(eta_t[u], vtz[u]));
    ft2[u] = add(add(mul(ftx[u], ftx[u]), mul(fty[u], fty[u])), mul(ftz[u], ftz[u]));
    fcrit[u] = mul(C.mu, _mm512_andnot_pd(C.sign, fn[u]));
    slide[u] = _mm512_cmp_pd_mask(ft2[u], mul(fcrit[u], fcrit[u]), _CMP_GT_OQ) & touch[u];
    any_slide |= slide[u];
  }
  if (any_slide) {
    // Sliding: |F_t| = mu |F_n|, and the spring that force implies.
    __m512d scale[U];
    for (int u = 0; u < U; ++u) scale[u] = _mm512_sqrt_pd(ft2[u]);
    for (int u = 0; u < U; ++u) scale[u] = _mm512_div_pd(fcrit[u], scale[u]);
    for (int u = 0; u < U; ++u) {
      ftx[u] = _mm512_mask_mul_pd(ftx[u], slide[u], ftx[u], scale[u]);
      fty[u] = _mm512_mask_mul_pd(fty[u], slide[u], fty[u], scale[u]);
      ftz[u] = _mm512_mask_mul_pd(ftz[u], slide[u], ftz[u], scale[u]);
      hx[u] = _mm512_mask_mov_pd(hx[u], slide[u], mul(C.neg_inv_kt, add(ftx[u], mul(eta_t[u], vtx[u]))));
      hy[u] = _mm512_mask_mov_pd(hy[u], slide[u], mul(C.neg_inv_kt, add(fty[u], mul(eta_t[u], vty[u]))));
      hz[u] = _mm512_mask_mov_pd(hz[u], slide[u], mul(C.neg_inv_kt, add(ftz[u], mul(eta_t[u], vtz[u]))));
    }
  }
  // Pairs not in contact lose their spring and exert nothing.
  for (int u = 0; u < U; ++u)
    store_history(R.history + k0 + 8 * u, _mm512_maskz_mov_pd(touch[u], hx[u]), _mm512_maskz_mov_pd(touch[u], hy[u]),
                  _mm512_maskz_mov_pd(touch[u], hz[u]));

  // Force F = F_n n + F_t on i; torques -r n x F_t on i and on j.
  __m512d fx[U], fy[U], fz[U], tix[U], tiy[U], tiz[U], tjx[U], tjy[U], tjz[U];
  for (int u = 0; u < U; ++u) {
    fx[u] = _mm512_maskz_mov_pd(touch[u], add(mul(fn[u], nx[u]), ftx[u]));
    fy[u] = _mm512_maskz_mov_pd(touch[u], add(mul(fn[u], ny[u]), fty[u]));
    fz[u] = _mm512_maskz_mov_pd(touch[u], add(mul(fn[u], nz[u]), ftz[u]));
    const __m512d cx = sub(mul(ny[u], ftz[u]), mul(nz[u], fty[u]));
    const __m512d cy = sub(mul(nz[u], ftx[u]), mul(nx[u], ftz[u]));
    const __m512d cz = sub(mul(nx[u], fty[u]), mul(ny[u], ftx[u]));
    const __m512d neg_ri = _mm512_xor_pd(a[u].r, C.sign), neg_rj = _mm512_xor_pd(b[u].r, C.sign);
    tix[u] = _mm512_maskz_mov_pd(touch[u], mul(neg_ri, cx));
    tiy[u] = _mm512_maskz_mov_pd(touch[u], mul(neg_ri, cy));
    tiz[u] = _mm512_maskz_mov_pd(touch[u], mul(neg_ri, cz));
    tjx[u] = _mm512_maskz_mov_pd(touch[u], mul(neg_rj, cx));
    tjy[u] = _mm512_maskz_mov_pd(touch[u], mul(neg_rj, cy));
    tjz[u] = _mm512_maskz_mov_pd(touch[u], mul(neg_rj, cz));
  }

  // Overlap diagnosis: largest delta / min(r_i, r_j), and the first NaN.
  const __m512i lane = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
  for (int u = 0; u < U; ++u) {
    const __m512d ratio = _mm512_div_pd(delta[u], _mm512_min_pd(a[u].r, b[u].r));
    const __m512i kv = _mm512_add_epi64(_mm512_set1_epi64(static_cast<long long>(k0 + 8 * u)), lane);
    const __mmask8 better = _mm512_cmp_pd_mask(ratio, S.best, _CMP_GT_OQ) & touch[u];
    S.best = _mm512_mask_mov_pd(S.best, better, ratio);
    S.best_overlap = _mm512_mask_mov_pd(S.best_overlap, better, delta[u]);
    S.best_k = _mm512_mask_mov_epi64(S.best_k, better, kv);
    const __mmask8 nan =
        _mm512_cmp_pd_mask(ratio, ratio, _CMP_UNORD_Q) & touch[u] & static_cast<__mmask8>(~S.nan_seen);
    S.nan_k = _mm512_mask_mov_epi64(S.nan_k, nan, kv);
    S.nan_seen |= nan;
  }

  if constexpr (kStress) {
    // Products in the vector, sums in pair order: the stress is the scalar path's, bit for bit
    // (a fixed-stress controller feeds it back every step).
    for (int u = 0; u < U; ++u) {
      alignas(64) double prod[9][8];
      const __m512d d[3] = {dx[u], dy[u], dz[u]}, f[3] = {fx[u], fy[u], fz[u]};
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 3; ++q) _mm512_store_pd(prod[3 * r + q], mul(d[r], f[q]));
      // All 8 lanes, in order and without branches: an idle lane adds a zero product, which
      // changes no sum (the sums start at +0, so they never are -0).
      for (int l = 0; l < 8; ++l)
        for (int q = 0; q < 9; ++q) S.vir[q] += prod[q][l];
      S.contacts += __builtin_popcount(touch[u]);
    }
  }

  // Rows [F, 0, T_i, 0] for i and [-F, 0, T_j, 0] for j, added in pair order (x + (-F) is
  // x - F exactly; the -0 of idle lanes adds nothing).
  for (int u = 0; u < U; ++u) {
    __m512d gx = _mm512_xor_pd(fx[u], C.sign), gy = _mm512_xor_pd(fy[u], C.sign), gz = _mm512_xor_pd(fz[u], C.sign);
    __m512d zi = C.zero, zi2 = C.zero, zj = C.zero, zj2 = C.zero;
    transpose8(fx[u], fy[u], fz[u], zi, tix[u], tiy[u], tiz[u], zi2);
    transpose8(gx, gy, gz, zj, tjx[u], tjy[u], tjz[u], zj2);
    const std::int32_t* ii = R.pair_i + k0 + 8 * u;
    const std::int32_t* dj = (kSpill ? R.dest_j : R.pair_j) + k0 + 8 * u;
    add_row(wrench + ii[0], fx[u]);
    add_row(wrench + dj[0], gx);
    add_row(wrench + ii[1], fy[u]);
    add_row(wrench + dj[1], gy);
    add_row(wrench + ii[2], fz[u]);
    add_row(wrench + dj[2], gz);
    add_row(wrench + ii[3], zi);
    add_row(wrench + dj[3], zj);
    add_row(wrench + ii[4], tix[u]);
    add_row(wrench + dj[4], tjx[u]);
    add_row(wrench + ii[5], tiy[u]);
    add_row(wrench + dj[5], tjy[u]);
    add_row(wrench + ii[6], tiz[u]);
    add_row(wrench + dj[6], tjz[u]);
    add_row(wrench + ii[7], zi2);
    add_row(wrench + dj[7], zj2);
  }
}

template <bool kStress, bool kSpill>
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

  constexpr int kU = 1;
  std::size_t k = R.begin;
  for (; k + 8 * kU <= R.end; k += 8 * kU) chunks<kU, kStress, kSpill>(C, R, k, S);
  for (; k + 8 <= R.end; k += 8) chunks<1, kStress, kSpill>(C, R, k, S);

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

std::size_t avx512_forces(const Params& p, const Range& r, Accum& a) { return run<false, false>(p, r, a); }
std::size_t avx512_forces_stress(const Params& p, const Range& r, Accum& a) { return run<true, false>(p, r, a); }
std::size_t avx512_forces_spill(const Params& p, const Range& r, Accum& a) { return run<false, true>(p, r, a); }
std::size_t avx512_forces_spill_stress(const Params& p, const Range& r, Accum& a) { return run<true, true>(p, r, a); }

}  // namespace grains::pair_loop
