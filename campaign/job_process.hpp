#pragma once
// One job as a child process: fork/exec of the grains executable in the job's own process
// group, stdout and stderr captured to files in the job directory, killed (SIGTERM, so it can
// checkpoint) when the campaign process dies however it dies (PR_SET_PDEATHSIG). The job
// directory's lock (flock) is inherited by the child, so it stays held until both the
// campaign process and the run are gone: a new campaign process never starts a job whose old
// run is still writing its checkpoint.
#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace grains::campaign {

// An exclusive flock on a file (created if missing), close-on-exec. Move-only.
class DirectoryLock {
 public:
  static std::optional<DirectoryLock> try_acquire(const std::string& path);
  ~DirectoryLock();
  DirectoryLock(DirectoryLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  DirectoryLock& operator=(DirectoryLock&& o) noexcept;
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  int fd() const { return fd_; }

 private:
  explicit DirectoryLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

struct ChildSpec {
  std::string executable;
  std::vector<std::string> args;  // without argv[0]
  std::string stdout_path, stderr_path;
  int inherit_fd = -1;            // kept open across exec (the job lock)
};

// Starts the child; throws std::runtime_error when fork fails. The child's signal mask is
// cleared (the scheduler blocks the signals it waits for).
pid_t start_child(const ChildSpec& spec);

// How a child ended, from waitpid's status.
struct ExitStatus {
  int code = 0;    // exit code when exited
  int signal = 0;  // terminating signal, else 0
  bool exited() const { return signal == 0; }
  int as_int() const { return signal ? -signal : code; }  // job_runs.exit_code
  std::string describe() const;  // "exit code 3", "killed by signal 9 (SIGKILL)"
};
ExitStatus decode_wait_status(int status);

// Runs a command and returns its stdout and stderr together (for `grains run --help`).
std::string capture_output(const std::string& executable, const std::vector<std::string>& args);

// The running executable (/proc/self/exe).
std::string current_executable();

}  // namespace grains::campaign

namespace grains::campaign {

// A command run to its end: its exit status and what it wrote to stdout and stderr.
struct CommandResult {
  ExitStatus status;
  std::string out, err;
  bool ok() const { return status.exited() && status.code == 0; }
};
// Runs argv[0] (searched in PATH) with stdin from /dev/null; throws std::runtime_error when it
// cannot be started (exit 127: not found).
CommandResult run_command(const std::vector<std::string>& argv);

}  // namespace grains::campaign
