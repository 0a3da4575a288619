#pragma once
// The hot loops of the implicit lubrication solve (squeeze_lubrication.cpp), in two
// implementations with the same bits: the portable scalar one (lubrication_kernels.cpp) and an
// AVX-512 one (lubrication_kernels_avx512.cpp, entered only when the CPU has it; core/simd.hpp).
// tests/test_lubrication_kernels.cpp checks that both agree exactly.
//
// Layout. Particle vectors hold 4 doubles per particle (x, y, z, 0), for `stride` particles: the
// count rounded up to a multiple of 8 (padding particles: unit mass, no pairs, zero vectors).
// The inverses of the 3x3 diagonal blocks are stored by pairs of particles (2k, 2k + 1), 24
// doubles: column c of each (as x, y, z, 0) at 8 c + 4 (i mod 2), so that one 8-wide vector
// holds a column of both. Sums over vector entries are kept in 8 lanes (lane = entry mod 8) and
// reduced by reduce8 in a fixed order, so that both implementations round alike.
#include <cstddef>
#include <cstdint>

#include "core/simd.hpp"

namespace grains::lub {

constexpr std::size_t kLanes = 8;
inline double reduce8(const double* a) { return ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])); }

// Entry of the inverse block of particle i: row a, column c (symmetric).
inline std::size_t block_entry(std::size_t i, int a, int c) { return 24 * (i / 2) + 8 * c + 4 * (i % 2) + a; }

// A pair of the product: its block is g g^T (g first: one 32-byte row holds g and the indices).
struct SolverPair {
  double gx, gy, gz;
  std::int32_t i, j;
};
static_assert(sizeof(SolverPair) == 32, "SolverPair must stay 32 bytes");

// The Verlet list screened for lubricated pairs: pairs k in [begin, end) with
// h = |d| - r_i - r_j <= h_max (d: minimum image of x_i - x_j), in list order, appended at
// `count`; for each, i, j, d, r_i, r_j and dvx (the Lees-Edwards velocity shift of j's image).
struct ScreenInput {
  const std::int32_t *pair_i, *pair_j;
  const void* body;  // const Body* (state/particles.hpp)
  std::size_t begin, end;
  double lx, ly, lz, half_ly, offset, jump, h_max;
};
struct ScreenOutput {
  std::int32_t *i, *j;
  double *dx, *dy, *dz, *dvx, *ri, *rj;
  std::size_t count;
};

// From the screened d, radii and dvx: the unit normal n, kappa/h (viscosity factor k6 = 6 pi eta,
// h_min) and the shift n . dvx, for pairs [0, count).
struct PairValues {
  const double *dx, *dy, *dz, *dvx, *ri, *rj;
  double *nx, *ny, *nz, *c, *shift;
  std::size_t count;
  double k6, h_min;
};

struct Kernels {
  // Appends the lubricated pairs of in.begin..in.end to out (out.count updated).
  void (*screen)(const ScreenInput& in, ScreenOutput& out);
  void (*values)(const PairValues& p);
  // g = sqrt(h c) n for pairs [0, count).
  void (*scale)(const double* nx, const double* ny, const double* nz, const double* c, double h, double* gx,
                double* gy, double* gz, std::size_t count);
  // The product's pair records sp[k] = (g, i, j) for pairs [0, count), and each pair's g g^T added
  // to both members' blocks (8 doubles per particle: xx, xy, xz, yy, yz, zz, 0, 0).
  void (*pair_blocks)(const double* gx, const double* gy, const double* gz, const std::int32_t* pi,
                      const std::int32_t* pj, std::size_t count, SolverPair* sp, double* blocks);
  // The inverses of the blocks of particles [0, stride) into block_entry's layout.
  void (*block_inverse)(const double* blocks, double* inv, std::size_t stride);
  // The diagonal part of the product over n doubles (4 per particle): with z (not null), first
  // v = z + beta v; then out = d v. Returns v . out.
  double (*diagonal)(const double* d, const double* z, double beta, double* v, double* out, std::size_t n);
  // The pair part of the product, pairs sorted by i: out_i += sum g (g . (v_i - v_j)), out_j
  // likewise; returns sum (g . (v_i - v_j))^2 (= v . R v).
  double (*pairs)(const SolverPair* pairs, std::size_t count, const double* v, double* out);
  // x += alpha s, r -= alpha q (4 stride doubles each); with a block inverse (not null), z = inv r.
  // Returns |r|^2 and, with inv, r . z.
  void (*update)(double alpha, const double* s, const double* q, double* x, double* r, const double* inv, double* z,
                 std::size_t stride, double* rr, double* rz);
};

const Kernels& kernels(SimdPath path);

}  // namespace grains::lub
