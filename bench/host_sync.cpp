// What two threads cost each other on this host (docs/performance.md, "Two threads"): the round
// trip of one cache line between two pinned threads, an OpenMP fork/join and barrier, and a
// streaming pass over 256 KB on one and on two threads.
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
}  // namespace

int main() {
  std::printf("cache line round trip, cpu 0 <-> 1: %.0f ns\n", line_round_trip_ns(200000));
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
