#include "integrate/velocity_verlet.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "integrate/verlet_kernels.hpp"

namespace grains {

namespace {
// Moves one particle; false when it is no longer finite. d2: its squared non-affine displacement.
inline bool drift_one(Body& q, Vec3& disp, const LeesEdwardsBox& box, double gdot, double dt, double& d2) {
  disp.x += (q.vx - gdot * q.y) * dt;
  disp.y += q.vy * dt;
  disp.z += q.vz * dt;
  q.x += q.vx * dt;
  q.y += q.vy * dt;
  q.z += q.vz * dt;
  d2 = dot(disp, disp);
  if (!(d2 < 1e300) || !std::isfinite(q.x + q.y + q.z)) return false;
  if (q.y >= box.ly || q.y < 0 || q.x >= box.lx || q.x < 0 || q.z >= box.lz || q.z < 0)
    box.wrap(q.x, q.y, q.z, q.vx);
  return true;
}

// Contiguous ranges, one per thread: the given ones (rows[r] .. rows[r + 1], r < threads; the
// contact loop's, so that a thread moves the particles whose forces it sums and their records
// stay in its core's cache), else equal ones as schedule(static). One thread runs without a
// parallel region.
template <class F>
void split(std::size_t n, int threads, const std::int32_t* rows, F&& f) {
  if (threads <= 1) {
    f(0, std::size_t{0}, n);
    return;
  }
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), m = omp_get_num_threads();
    for (int r = t; r < threads; r += m) {
      const std::size_t lo = rows ? static_cast<std::size_t>(rows[r]) : n * r / threads;
      const std::size_t hi = rows ? static_cast<std::size_t>(rows[r + 1]) : n * (r + 1) / threads;
      f(r, lo, hi);
    }
  }
}

template <bool kKick>
DriftResult move_scalar(ParticleState& p, const LeesEdwardsBox& box, double h, double dt, int threads,
                        const std::int32_t* rows) {
  Body* __restrict b = p.body.data();
  Vec3* __restrict disp = p.displacement.data();
  const Vec3* __restrict f = p.force.data();
  const Vec3* __restrict t = p.torque.data();
  const double gdot = box.shear_rate;
  constexpr int kMaxThreads = 256;
  const int nt = std::clamp(threads, 1, kMaxThreads);
  verlet::Moved part[kMaxThreads] = {};
  split(p.size(), nt, rows, [&](int r, std::size_t lo, std::size_t hi) {
    double max2 = 0;
    bool finite = true;
    for (std::size_t i = lo; i < hi; ++i) {
      if constexpr (kKick) kick_one(b[i], f[i], t[i], h);
      double d2;
      if (!drift_one(b[i], disp[i], box, gdot, dt, d2)) {
        finite = false;
        continue;
      }
      max2 = std::max(max2, d2);
    }
    part[r] = {max2, finite};
  });
  double max2 = 0;
  bool finite = true;
  for (int r = 0; r < nt; ++r) {
    max2 = std::max(max2, part[r].max2);
    finite = finite && part[r].finite;
  }
  return {std::sqrt(max2), finite};
}

#if defined(GRAINS_HAVE_AVX512_KERNEL)
void wrap_body(Body& q, const void* box) { static_cast<const LeesEdwardsBox*>(box)->wrap(q.x, q.y, q.z, q.vx); }

verlet::Move move_args(ParticleState& p, const LeesEdwardsBox& box, double h, double dt) {
  return {p.body.data(), p.displacement.data(), p.force.data(), p.torque.data(), h, dt, box.shear_rate,
          box.lx, box.ly, box.lz, wrap_body, &box};
}

template <bool kKick>
DriftResult move_avx512(ParticleState& p, const LeesEdwardsBox& box, double h, double dt, int threads,
                        const std::int32_t* rows) {
  const verlet::Move m = move_args(p, box, h, dt);
  constexpr int kMaxThreads = 256;
  const int nt = std::clamp(threads, 1, kMaxThreads);
  verlet::Moved part[kMaxThreads] = {};
  split(p.size(), nt, rows, [&](int t, std::size_t lo, std::size_t hi) {
    part[t] = kKick ? verlet::avx512_kick_drift(m, lo, hi) : verlet::avx512_drift(m, lo, hi);
  });
  double max2 = 0;
  bool finite = true;
  for (int t = 0; t < nt; ++t) {
    max2 = std::max(max2, part[t].max2);
    finite = finite && part[t].finite;
  }
  return {std::sqrt(max2), finite};
}
#endif

template <bool kKick>
DriftResult move(ParticleState& p, const LeesEdwardsBox& box, double h, double dt, int threads, SimdPath path,
                 const std::int32_t* rows) {
#if defined(GRAINS_HAVE_AVX512_KERNEL)
  if (path == SimdPath::Avx512 && avx512_supported()) return move_avx512<kKick>(p, box, h, dt, threads, rows);
#else
  (void)path;
#endif
  return move_scalar<kKick>(p, box, h, dt, threads, rows);
}
}  // namespace

void kick(ParticleState& p, double h, int threads, SimdPath path, const std::int32_t* rows) {
  const std::size_t n = p.size();
  const int nt = std::clamp(threads, 1, 256);
#if defined(GRAINS_HAVE_AVX512_KERNEL)
  if (path == SimdPath::Avx512 && avx512_supported()) {
    const verlet::Move m{p.body.data(), nullptr, p.force.data(), p.torque.data(), h, 0, 0, 0, 0, 0, nullptr, nullptr};
    split(n, nt, rows, [&](int, std::size_t lo, std::size_t hi) { verlet::avx512_kick(m, lo, hi); });
    return;
  }
#else
  (void)path;
#endif
  Body* __restrict b = p.body.data();
  const Vec3* __restrict f = p.force.data();
  const Vec3* __restrict t = p.torque.data();
  split(n, nt, rows, [&](int, std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) kick_one(b[i], f[i], t[i], h);
  });
}

DriftResult drift(ParticleState& p, const LeesEdwardsBox& box, double dt, int threads, SimdPath path,
                  const std::int32_t* rows) {
  return move<false>(p, box, 0.0, dt, threads, path, rows);
}

DriftResult kick_drift(ParticleState& p, const LeesEdwardsBox& box, double h, double dt, int threads, SimdPath path,
                       const std::int32_t* rows) {
  return move<true>(p, box, h, dt, threads, path, rows);
}

}  // namespace grains
