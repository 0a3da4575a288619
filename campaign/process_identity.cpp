#include "campaign/process_identity.hpp"

#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>

namespace grains::campaign {

namespace {
std::string boot_id() {
  static const std::string id = [] {
    std::ifstream in("/proc/sys/kernel/random/boot_id");
    std::string s;
    std::getline(in, s);
    return s;
  }();
  return id;
}

// Field 22 of /proc/<pid>/stat; the command name (field 2) may contain spaces and parentheses.
std::string start_ticks(long pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(in, line)) return "";
  const std::size_t close = line.rfind(')');
  if (close == std::string::npos) return "";
  std::istringstream rest(line.substr(close + 1));
  std::string field;
  for (int k = 3; k <= 22 && rest >> field; ++k)
    if (k == 22) return field;
  return "";
}
}  // namespace

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "localhost";
  return buf;
}

ProcessIdentity process_identity(long pid) {
  ProcessIdentity p;
  p.host = host_name();
  p.pid = pid;
  const std::string ticks = start_ticks(pid);
  p.start = ticks.empty() ? "" : boot_id() + ":" + ticks;
  return p;
}

ProcessIdentity this_process() { return process_identity(static_cast<long>(getpid())); }

Liveness liveness(const ProcessIdentity& p) {
  if (p.host != host_name()) return Liveness::Unknown;
  if (p.pid <= 0) return Liveness::Gone;
  const ProcessIdentity now = process_identity(p.pid);
  if (now.start.empty()) return Liveness::Gone;
  if (!p.start.empty() && now.start != p.start) return Liveness::Gone;  // the pid was reused
  return Liveness::Alive;
}

int available_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return n;
  }
  const long n = sysconf(_SC_NPROCESSORS_ONLN);
  return n > 0 ? static_cast<int>(n) : 1;
}

double unix_time() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

}  // namespace grains::campaign
