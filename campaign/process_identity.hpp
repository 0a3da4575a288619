#pragma once
// Who holds a job: host name, pid and the process start time (boot id + start ticks), so a pid
// reused after a crash or a reboot is not mistaken for the campaign process that claimed it.
#include <string>

namespace grains::campaign {

struct ProcessIdentity {
  std::string host;
  long pid = 0;
  std::string start;  // "<boot id>:<start ticks>", "" when unknown
};

ProcessIdentity this_process();
ProcessIdentity process_identity(long pid);  // start "" if there is no such process
std::string host_name();

enum class Liveness { Alive, Gone, Unknown };  // Unknown: another host, cannot tell
Liveness liveness(const ProcessIdentity& p);

// CPUs this process may run on (sched_getaffinity), at least 1.
int available_cores();

// Seconds since the Unix epoch.
double unix_time();

}  // namespace grains::campaign
