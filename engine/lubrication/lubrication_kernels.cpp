// The portable implementation of lubrication_kernels.hpp, and the choice between it and the
// AVX-512 one. Operation for operation the AVX-512 kernels do the same (no FMA contraction in
// either file), lane l of a vector being the scalar loop's lane l.
#include "lubrication/lubrication_kernels.hpp"

#include <cmath>

#include "state/particles.hpp"

namespace grains::lub {

#if defined(GRAINS_HAVE_AVX512_KERNEL)
const Kernels& avx512_kernels();
#endif

namespace {

constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52: x + kMagic - kMagic rounds to nearest

void screen(const ScreenInput& in, ScreenOutput& out) {
  const Body* __restrict body = static_cast<const Body*>(in.body);
  std::size_t at = out.count;
  for (std::size_t k = in.begin; k < in.end; ++k) {
    const std::int32_t i = in.pair_i[k], j = in.pair_j[k];
    const Body& a = body[i];
    const Body& b = body[j];
    double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    // Minimum image without branches (the pairs that cross y are few but unpredictable).
    const bool up = dy > in.half_ly;
    const bool down = !up && dy < -in.half_ly;
    dy = up ? dy - in.ly : (down ? dy + in.ly : dy);
    dx = up ? dx - in.offset : (down ? dx + in.offset : dx);
    const double dvx = up ? -in.jump : (down ? in.jump : 0.0);
    dx -= in.lx * ((dx / in.lx + kMagic) - kMagic);
    dz -= in.lz * ((dz / in.lz + kMagic) - kMagic);
    const double reach = a.radius + b.radius + in.h_max;
    const double r2 = dx * dx + dy * dy + dz * dz;
    // In range when h = |d| - r_i - r_j <= h_max; the squared distance rejects most of the rest
    // (with a margin far above round-off), the exact test follows. A NaN distance stays.
    if (r2 > reach * reach * (1.0 + 1e-9)) continue;
    if (std::sqrt(r2) - a.radius - b.radius > in.h_max) continue;
    out.i[at] = i;
    out.j[at] = j;
    out.dx[at] = dx;
    out.dy[at] = dy;
    out.dz[at] = dz;
    out.dvx[at] = dvx;
    out.ri[at] = a.radius;
    out.rj[at] = b.radius;
    ++at;
  }
  out.count = at;
}

void values(const PairValues& p) {
  for (std::size_t k = 0; k < p.count; ++k) {
    const double dx = p.dx[k], dy = p.dy[k], dz = p.dz[k];
    const double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double ri = p.ri[k], rj = p.rj[k];
    const double h = dist - ri - rj;
    const double inv = 1.0 / dist;
    const double nx = dx * inv;
    p.nx[k] = nx;
    p.ny[k] = dy * inv;
    p.nz[k] = dz * inv;
    // kappa / max(h, h_min), kappa = 6 pi eta (r_i r_j / (r_i + r_j))^2 (SqueezeLubrication::coefficient).
    const double a = ri * rj / (ri + rj);
    p.c[k] = p.k6 * a * a / (h < p.h_min ? p.h_min : h);
    p.shift[k] = nx * p.dvx[k];
  }
}

void scale(const double* nx, const double* ny, const double* nz, const double* c, double h, double* gx, double* gy,
           double* gz, std::size_t count) {
  for (std::size_t k = 0; k < count; ++k) {
    const double g = std::sqrt(h * c[k]);
    gx[k] = g * nx[k];
    gy[k] = g * ny[k];
    gz[k] = g * nz[k];
  }
}

void pair_blocks(const double* gx, const double* gy, const double* gz, const std::int32_t* pi, const std::int32_t* pj,
                 std::size_t count, SolverPair* sp, double* blocks) {
  for (std::size_t k = 0; k < count; ++k) {
    const double x = gx[k], y = gy[k], z = gz[k];
    sp[k] = {x, y, z, pi[k], pj[k]};
    const double add[6] = {x * x, x * y, x * z, y * y, y * z, z * z};
    double* di = blocks + 8 * static_cast<std::size_t>(pi[k]);
    double* dj = blocks + 8 * static_cast<std::size_t>(pj[k]);
    for (int c = 0; c < 6; ++c) {
      di[c] += add[c];
      dj[c] += add[c];
    }
  }
}

void block_inverse(const double* blocks, double* inv, std::size_t stride) {
  for (std::size_t i = 0; i < stride; ++i) {
    const double* d = blocks + 8 * i;
    const double a = d[0], b = d[1], c = d[2], e = d[3], f = d[4], g = d[5];
    // Cofactors of the symmetric positive definite block [[a b c] [b e f] [c f g]].
    const double c00 = e * g - f * f, c01 = c * f - b * g, c02 = b * f - c * e;
    const double c11 = a * g - c * c, c12 = b * c - a * f, c22 = a * e - b * b;
    const double inv_det = 1.0 / (a * c00 + b * c01 + c * c02);
    const double m[3][3] = {{c00, c01, c02}, {c01, c11, c12}, {c02, c12, c22}};
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) inv[block_entry(i, r, k)] = m[r][k] * inv_det;
    for (int k = 0; k < 3; ++k) inv[block_entry(i, 3, k)] = 0;
  }
}

// The scalar loops below go particle by particle over x, y, z only: the 4th entries (always
// zero) are left alone, and their lanes (3 and 7) of the sums stay zero, where the vector path
// adds signed zeros: no result differs.
template <bool kZ>
double diagonal_impl(const double* __restrict d, const double* __restrict z, double beta, double* __restrict v,
                     double* __restrict out, std::size_t n) {
  double acc[kLanes] = {};
  for (std::size_t k = 0; k < n; k += kLanes)
    for (std::size_t h = 0; h < kLanes; h += 4)
      for (std::size_t c = 0; c < 3; ++c) {
        const std::size_t e = k + h + c;
        if constexpr (kZ) v[e] = z[e] + beta * v[e];
        out[e] = d[e] * v[e];
        acc[h + c] += v[e] * out[e];
      }
  return reduce8(acc);
}

double diagonal(const double* d, const double* z, double beta, double* v, double* out, std::size_t n) {
  return z ? diagonal_impl<true>(d, z, beta, v, out, n) : diagonal_impl<false>(d, z, beta, v, out, n);
}

double pairs(const SolverPair* __restrict sp, std::size_t count, const double* __restrict v, double* __restrict out) {
  // i's share is summed in registers and stored once per run of equal i.
  double vav = 0;
  std::size_t cur = 0;
  double vi[3] = {0, 0, 0}, acc[3] = {0, 0, 0};
  bool open = false;
  for (std::size_t k = 0; k < count; ++k) {
    const SolverPair& e = sp[k];
    const std::size_t i = 4 * static_cast<std::size_t>(e.i), j = 4 * static_cast<std::size_t>(e.j);
    if (!open || i != cur) {
      if (open) {
        out[cur] += acc[0];
        out[cur + 1] += acc[1];
        out[cur + 2] += acc[2];
      }
      cur = i;
      open = true;
      vi[0] = v[i];
      vi[1] = v[i + 1];
      vi[2] = v[i + 2];
      acc[0] = acc[1] = acc[2] = 0;
    }
    const double w = e.gx * (vi[0] - v[j]) + e.gy * (vi[1] - v[j + 1]) + e.gz * (vi[2] - v[j + 2]);
    vav += w * w;
    acc[0] += w * e.gx;
    acc[1] += w * e.gy;
    acc[2] += w * e.gz;
    out[j] -= w * e.gx;
    out[j + 1] -= w * e.gy;
    out[j + 2] -= w * e.gz;
  }
  if (open) {
    out[cur] += acc[0];
    out[cur + 1] += acc[1];
    out[cur + 2] += acc[2];
  }
  return vav;
}

template <bool kS, bool kInv>
void update_impl(double alpha, const double* __restrict s, const double* __restrict q, double* __restrict x,
                 double* __restrict r, const double* __restrict inv, double* __restrict z, std::size_t stride,
                 double* rr_out, double* rz_out) {
  double rr[kLanes] = {}, rz[kLanes] = {};
  for (std::size_t i = 0; i < stride; i += 2) {
    // Particles i and i + 1: lanes 0-2 and 4-6.
    const std::size_t k0 = 4 * i;
    for (std::size_t h = 0; h < kLanes; h += 4)
      for (std::size_t c = 0; c < 3; ++c) {
        const std::size_t e = k0 + h + c;
        if constexpr (kS) x[e] += alpha * s[e];
        r[e] -= alpha * q[e];
        rr[h + c] += r[e] * r[e];
      }
    if constexpr (kInv) {
      const double* m = inv + 24 * (i / 2);
      for (std::size_t h = 0; h < kLanes; h += 4) {
        const double rx = r[k0 + h], ry = r[k0 + h + 1], rzc = r[k0 + h + 2];
        for (std::size_t c = 0; c < 3; ++c) {
          const std::size_t l = h + c;
          const double zl = m[l] * rx + m[8 + l] * ry + m[16 + l] * rzc;
          z[k0 + l] = zl;
          rz[l] += r[k0 + l] * zl;
        }
      }
    }
  }
  *rr_out = reduce8(rr);
  if constexpr (kInv) *rz_out = reduce8(rz);
}

void update(double alpha, const double* s, const double* q, double* x, double* r, const double* inv, double* z,
            std::size_t stride, double* rr, double* rz) {
  if (s && inv)
    update_impl<true, true>(alpha, s, q, x, r, inv, z, stride, rr, rz);
  else if (s)
    update_impl<true, false>(alpha, s, q, x, r, inv, z, stride, rr, rz);
  else if (inv)
    update_impl<false, true>(alpha, s, q, x, r, inv, z, stride, rr, rz);
  else
    update_impl<false, false>(alpha, s, q, x, r, inv, z, stride, rr, rz);
}

const Kernels kScalar{screen, values, scale, pair_blocks, block_inverse, diagonal, pairs, update};

}  // namespace

const Kernels& kernels(SimdPath path) {
#if defined(GRAINS_HAVE_AVX512_KERNEL)
  if (path == SimdPath::Avx512 && avx512_supported()) return avx512_kernels();
#else
  (void)path;
#endif
  return kScalar;
}

}  // namespace grains::lub
