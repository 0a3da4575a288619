#pragma once
// Error types: every failure a user can cause names what was wrong and what is allowed.
#include <stdexcept>
#include <string>

namespace grains {

// Bad input (scene, campaign, command line): the message names the field and the allowed range.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A run that went unstable: the message names the pair, the overlap and a safe time step.
struct InstabilityError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A checkpoint that cannot be used (other version, other scene, truncated, corrupted).
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace grains

namespace grains {
// The exit status of grains and of the jobs a campaign runs (README "Exit status").
namespace exit_code {
inline constexpr int done = 0;
inline constexpr int internal_error = 1;  // also: a campaign with failed jobs left
inline constexpr int bad_input = 2;
inline constexpr int unstable = 3;
inline constexpr int checkpoint_refused = 4;
inline constexpr int signal_base = 128;  // + the signal: stopped by SIGINT (130) or SIGTERM (143)
inline constexpr int stopped_by(int signal) { return signal_base + signal; }
// Whether an exit status says "stopped by SIGINT or SIGTERM" (checkpoint written).
inline constexpr bool is_interrupted(int status) { return status == signal_base + 2 || status == signal_base + 15; }
}  // namespace exit_code

// A run stopped by SIGINT/SIGTERM after writing its checkpoint.
struct Interrupted : std::runtime_error {
  int signal;
  Interrupted(int sig, const std::string& what) : std::runtime_error(what), signal(sig) {}
};
}  // namespace grains
