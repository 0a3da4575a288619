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
// A run stopped by SIGINT/SIGTERM after writing its checkpoint.
struct Interrupted : std::runtime_error {
  int signal;
  Interrupted(int sig, const std::string& what) : std::runtime_error(what), signal(sig) {}
};
}  // namespace grains
