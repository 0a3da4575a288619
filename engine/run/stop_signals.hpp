#pragma once
// SIGINT/SIGTERM ask a run to stop: the handler only records the signal; the step loop
// notices it between steps, writes a checkpoint and stops cleanly.
namespace grains {

void install_stop_handlers();
int stop_signal();          // 0 when no stop was requested
void clear_stop_signal();
void request_stop(int sig);  // as if the signal had arrived (tests)

}  // namespace grains
