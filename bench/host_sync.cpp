// What two threads cost each other on this host (docs/performance.md, "Two threads"): the round
// trip of one cache line between two pinned threads, an OpenMP fork/join and barrier, and a
// streaming pass over 256 KB on one and on two threads; a halo exchange as a two-thread domain
// split would need it per step, bare and hidden behind work (ordinary and streaming stores);
// and whether the two cpus slow each other down when they share nothing.
//   build/bench/host_sync
#include <emmintrin.h>
#include <omp.h>

#include <algorithm>
#include <cstdlib>
#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

namespace {
void pin(int cpu) {
  cpu_set_t s;
  CPU_ZERO(&s);
  CPU_SET(cpu, &s);
  pthread_setaffinity_np(pthread_self(), sizeof(s), &s);
}

// Two threads of their own, pinned to cpus 0 and 1 (the main thread stays unpinned, so that the
// OpenMP threads it starts later may use both cpus).
double line_round_trip_ns(int rounds) {
  alignas(64) static std::atomic<int> flag{0};
  flag = 0;
  double ns = 0;
  std::thread other([&] {
    pin(1);
    for (int i = 0; i < rounds; ++i) {
      while (flag.load(std::memory_order_acquire) != 2 * i + 1) {
      }
      flag.store(2 * i + 2, std::memory_order_release);
    }
  });
  std::thread first([&] {
    pin(0);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < rounds; ++i) {
      flag.store(2 * i + 1, std::memory_order_release);
      while (flag.load(std::memory_order_acquire) != 2 * i + 2) {
      }
    }
    ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count() / rounds;
  });
  first.join();
  other.join();
  return ns;
}

// A halo exchange as a two-thread domain split would need it each step: both threads write an
// export buffer of `bytes` (their boundary particles' records), raise a flag, wait for the
// other's flag and read the other's buffer in sequence (prefetchable, no random partners).
// Double buffered: a thread at round r + 2 reuses the buffer of round r only after the other's
// flag of round r + 1, which the other raises after reading round r. Hidden behind work: after
// raising its flag each thread does `passes` passes (0: the bare exchange)
// over a private 64 KB array (standing in for the interior pairs), in 64 chunks; from the chunk
// at which it sees the other's flag it prefetches a share of the other's buffer per chunk; then
// it reads the buffer. `streaming`: the export buffer is written with non-temporal stores (to
// memory, not into the writer's cache), so the writer needs no ownership of lines the other core
// read last time. Returns microseconds per round; `alone`: one thread, the work and a read of its
// own buffer (no flags): what a perfectly hidden exchange would cost.
double hidden_halo_us(std::size_t bytes, int passes, int rounds, bool alone, bool streaming) {
  const std::size_t n = bytes / sizeof(double), lines = bytes / 64;
  double* buf[2][2];
  for (auto& t : buf)
    for (auto& b : t) {
      b = static_cast<double*>(std::aligned_alloc(64, (bytes + 63) / 64 * 64));
      std::fill(b, b + n, 0.0);
    }
  struct alignas(64) Flag {
    std::atomic<int> v{-1};
  };
  static Flag flag[2];
  flag[0].v = flag[1].v = -1;
  double us = 0;
  volatile double sink = 0;
  auto body = [&](int me, int cpu) {
    pin(cpu);
    const int other = alone ? me : 1 - me;
    std::vector<double> work(8192, 1.0);
    double acc[8] = {};
    constexpr int kChunks = 64;
    const std::size_t chunk = work.size() / kChunks;
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < rounds; ++r) {
      double* out = buf[me][r & 1];
      const double v = static_cast<double>(r);
      if (streaming) {
        const __m128d vv = _mm_set1_pd(v);
        for (std::size_t k = 0; k + 2 <= n; k += 2) _mm_stream_pd(out + k, vv);
        _mm_sfence();  // the streamed lines are visible before the flag
      } else {
        for (std::size_t k = 0; k < n; ++k) out[k] = v;
      }
      if (!alone) flag[me].v.store(r, std::memory_order_release);
      const char* in = reinterpret_cast<const char*>(buf[other][r & 1]);
      bool ready = alone;
      std::size_t fetched = 0;
      for (int p = 0; p < passes; ++p)
        for (int c = 0; c < kChunks; ++c) {
          for (std::size_t k = c * chunk; k < (c + 1) * chunk; ++k) work[k] = work[k] * 1.0000001 + 1e-9;
          if (!ready) ready = flag[other].v.load(std::memory_order_acquire) >= r;
          if (ready && !alone) {
            const std::size_t until = std::min(lines, fetched + lines / kChunks + 1);
            for (; fetched < until; ++fetched) __builtin_prefetch(in + 64 * fetched);
          }
        }
      while (!ready) ready = flag[other].v.load(std::memory_order_acquire) >= r;
      const double* inv = buf[other][r & 1];
      for (std::size_t k = 0; k < n; k += 8)
        for (int l = 0; l < 8; ++l) acc[l] += inv[k + l];
    }
    if (me == 0) us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / rounds;
    for (const double a : acc) sink = sink + a;
    sink = sink + work[0];
  };
  if (alone) {
    std::thread a(body, 0, 0);
    a.join();
  } else {
    std::thread a(body, 0, 0), b(body, 1, 1);
    a.join();
    b.join();
  }
  for (auto& t : buf)
    for (auto& b : t) std::free(b);
  return us;
}

// Two threads that share nothing: each updates random entries of its own `bytes` array (a pair
// loop's access pattern on a private working set). Microseconds per pass on cpu 0 and cpu 1,
// each alone and both at once: whether the two cpus slow each other down without sharing data
// (a shared cache or core of the host), which no partitioning of the work can avoid.
void private_work_us(std::size_t bytes, int passes, bool run0, bool run1, double out[2]) {
  auto body = [&](int cpu) {
    pin(cpu);
    const std::size_t n = bytes / sizeof(double);
    std::vector<double> a(n, 1.0);
    std::vector<std::uint32_t> idx(n);
    std::uint64_t x = 88172645463325252ull + cpu;
    for (auto& i : idx) {
      x ^= x << 13, x ^= x >> 7, x ^= x << 17;
      i = static_cast<std::uint32_t>(x % n);
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (int p = 0; p < passes; ++p)
      for (std::size_t k = 0; k < n; ++k) a[idx[k]] = a[idx[k]] * 1.0000001 + 1e-9;
    out[cpu] = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / passes;
    volatile double sink = a[n / 2];
    (void)sink;
  };
  out[0] = out[1] = 0;
  std::thread t0, t1;
  if (run0) t0 = std::thread(body, 0);
  if (run1) t1 = std::thread(body, 1);
  if (run0) t0.join();
  if (run1) t1.join();
}
}  // namespace

int main() {
  std::printf("cache line round trip, cpu 0 <-> 1: %.0f ns\n", line_round_trip_ns(200000));
  // N = 2000, two threads: ~440 boundary particles each way, 80 B each (position, velocity,
  // spin, radius) for the halo, 48 B (force, torque) for a returned spill.
  for (const std::size_t bytes : {std::size_t{64}, std::size_t{21} << 10, std::size_t{35} << 10, std::size_t{56} << 10}) {
    const double two = hidden_halo_us(bytes, 0, 100000, false, false), one = hidden_halo_us(bytes, 0, 100000, true, false);
    std::printf("halo exchange of %6zu B each way: %.2f us per round on cpus 0 and 1 (write and read alone: %.2f us)\n",
                bytes, two, one);
  }
  for (const bool streaming : {false, true})
    for (const int passes : {1, 4}) {
      const std::size_t bytes = std::size_t{35} << 10;
      const double two = hidden_halo_us(bytes, passes, 50000, false, streaming);
      const double one = hidden_halo_us(bytes, passes, 50000, true, streaming);
      std::printf("halo of %zu B (%s stores) behind %d pass(es) of work: %.2f us per round on cpus 0 and 1 "
                  "(work alone: %.2f us)\n",
                  bytes, streaming ? "streaming" : "ordinary", passes, two, one);
    }
  for (const std::size_t kb : {std::size_t{256}, std::size_t{512}, std::size_t{2048}}) {
    double a[2], b[2], both[2];
    private_work_us(kb << 10, 400, true, false, a);
    private_work_us(kb << 10, 400, false, true, b);
    private_work_us(kb << 10, 400, true, true, both);
    std::printf("private random updates over %zu KB: alone %.1f us (cpu 0), %.1f us (cpu 1); both at once %.1f, %.1f us\n",
                kb, a[0], b[1], both[0], both[1]);
  }
  const int n = 200000;
  volatile double sink = 0;
  double t0 = omp_get_wtime();
  for (int k = 0; k < n; ++k) {
#pragma omp parallel num_threads(2)
    { sink = sink + 0; }
  }
  double t1 = omp_get_wtime();
#pragma omp parallel num_threads(2)
  {
    for (int k = 0; k < n; ++k) {
#pragma omp barrier
    }
  }
  double t2 = omp_get_wtime();
  std::printf("OpenMP fork/join %.2f us, barrier %.2f us (2 threads)\n", (t1 - t0) / n * 1e6, (t2 - t1) / n * 1e6);
  std::vector<double> a(32000, 1.0);  // 256 KB
  for (int nt : {1, 2}) {
    const int passes = 20000;
    const double s0 = omp_get_wtime();
    for (int rep = 0; rep < passes; ++rep) {
#pragma omp parallel num_threads(nt)
      {
        const int t = omp_get_thread_num(), m = omp_get_num_threads();
        const std::size_t lo = a.size() * t / m, hi = a.size() * (t + 1) / m;
        for (std::size_t i = lo; i < hi; ++i) a[i] = a[i] * 1.0000001 + 1e-9;
      }
    }
    std::printf("streaming pass over 256 KB, %d thread(s): %.2f us\n", nt, (omp_get_wtime() - s0) / passes * 1e6);
  }
  return 0;
}
