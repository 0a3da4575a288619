// What two threads cost each other on this host (docs/performance.md, "Two threads"): the round
// trip of one cache line between two pinned threads, an OpenMP fork/join and barrier, and a
// streaming pass over 256 KB on one and on two threads, and a halo exchange as a two-thread
// domain split would need it per step.
//   build/bench/host_sync
#include <omp.h>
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
// flag of round r + 1, which the other raises after reading round r. Returns microseconds per
// round; `local`: one thread writes and reads both buffers itself (the copy cost alone).
double halo_exchange_us(std::size_t bytes, int rounds, bool local) {
  const std::size_t n = bytes / sizeof(double);
  std::vector<double> buf[2][2];
  for (auto& t : buf)
    for (auto& b : t) b.assign(n, 0.0);
  struct alignas(64) Flag {
    std::atomic<int> v{-1};
  };
  static Flag flag[2];
  flag[0].v = flag[1].v = -1;
  double us = 0;
  volatile double sink = 0;
  auto body = [&](int me, int cpu) {
    pin(cpu);
    const int other = 1 - me;
    double acc[8] = {};
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < rounds; ++r) {
      double* out = buf[me][r & 1].data();
      for (std::size_t k = 0; k < n; ++k) out[k] = static_cast<double>(r);
      if (local) {
        double* out2 = buf[other][r & 1].data();
        for (std::size_t k = 0; k < n; ++k) out2[k] = static_cast<double>(r);
        for (std::size_t k = 0; k < n; k += 8)
          for (int l = 0; l < 8; ++l) acc[l] += out2[k + l];
        continue;
      }
      flag[me].v.store(r, std::memory_order_release);
      while (flag[other].v.load(std::memory_order_acquire) < r) {
      }
      const double* in = buf[other][r & 1].data();
      for (std::size_t k = 0; k < n; k += 8)
        for (int l = 0; l < 8; ++l) acc[l] += in[k + l];  // n is a multiple of 8
    }
    if (me == 0) us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / rounds;
    for (const double a : acc) sink = sink + a;
  };
  if (local) {
    std::thread a(body, 0, 0);
    a.join();
  } else {
    std::thread a(body, 0, 0), b(body, 1, 1);
    a.join();
    b.join();
  }
  return us;
}
}  // namespace

int main() {
  std::printf("cache line round trip, cpu 0 <-> 1: %.0f ns\n", line_round_trip_ns(200000));
  // N = 2000, two threads: ~440 boundary particles each way, 80 B each (position, velocity,
  // spin, radius) for the halo, 48 B (force, torque) for a returned spill.
  for (const std::size_t bytes : {std::size_t{0}, std::size_t{64}, std::size_t{21} << 10, std::size_t{35} << 10,
                                  std::size_t{56} << 10}) {
    const double two = halo_exchange_us(bytes, 100000, false), one = halo_exchange_us(bytes, 100000, true);
    std::printf("halo exchange of %6zu B each way: %.2f us per round on cpus 0 and 1 (copy alone on one: %.2f us)\n",
                bytes, two, one);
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
