#include "run/stop_signals.hpp"

#include <atomic>
#include <csignal>

namespace grains {

namespace {
std::atomic<int> g_signal{0};
extern "C" void on_stop(int sig) { g_signal.store(sig, std::memory_order_relaxed); }
}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int stop_signal() { return g_signal.load(std::memory_order_relaxed); }
void clear_stop_signal() { g_signal.store(0); }
void request_stop(int sig) { g_signal.store(sig); }

}  // namespace grains
