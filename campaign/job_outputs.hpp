#pragma once
// What a `grains run` leaves in its job directory, read back for the store: summary.json
// (written last and atomically, so its presence means the run finished), timeseries.csv,
// the progress file and the tail of the captured stderr.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace grains::campaign {

// File names inside a job directory.
namespace job_files {
inline constexpr const char* scene = "scene.json";
inline constexpr const char* summary = "summary.json";
inline constexpr const char* timeseries = "timeseries.csv";
inline constexpr const char* checkpoint = "checkpoint.bin";
inline constexpr const char* progress = "progress.json";
inline constexpr const char* stderr_log = "stderr.log";
inline constexpr const char* stdout_log = "stdout.log";
inline constexpr const char* lock = "lock";
inline constexpr const char* exit_status = "exit_status";  // a SLURM task's record of the run's exit status
}  // namespace job_files

// summary.json parsed, or nullopt when there is none. Throws std::runtime_error when it
// exists but is not a JSON object.
std::optional<nlohmann::json> read_summary(const std::string& job_dir);

struct Timeseries {
  std::vector<std::string> columns;            // header, as written
  std::vector<std::vector<std::string>> rows;  // cells as text (numbers), rows of the full width only
};
// Empty when the file is missing.
Timeseries read_timeseries(const std::string& path);

// The progress file ({"phase","strain","target_strain","steps","steps_per_second","eta_seconds"},
// and "estimates": {quantity: {"mean","stderr"}} of the measured window so far), if readable.
std::optional<nlohmann::json> read_progress(const std::string& path);

// The last lines of a log (at most max_lines and about max_bytes), trimmed.
std::string log_tail(const std::string& path, std::size_t max_lines = 20, std::size_t max_bytes = 4000);

}  // namespace grains::campaign
