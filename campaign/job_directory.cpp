#include "campaign/job_directory.hpp"

#include <filesystem>

#include "campaign/job_identity.hpp"
#include "campaign/job_outputs.hpp"
#include "io/checkpoint.hpp"

namespace grains::campaign {

namespace fs = std::filesystem;

bool can_resume(const std::string& dir) {
  return fs::exists(dir + "/" + job_files::checkpoint) && fs::exists(dir + "/" + job_files::scene);
}

void prepare_job_directory(Store& store, const std::string& id, int threads, bool resume) {
  const std::string dir = store.job_dir(id);
  fs::create_directories(dir);
  std::error_code ignored;
  fs::remove(dir + "/" + job_files::exit_status, ignored);
  if (resume) return;
  for (const char* f : {job_files::summary, job_files::timeseries, job_files::checkpoint, job_files::progress})
    fs::remove(dir + "/" + f, ignored);
  write_file_atomically(dir + "/" + job_files::scene, runnable_scene(store.job_scene(id), threads).dump(2) + "\n");
}

bool ingest_job_directory(Store& store, const ClaimedJob& job, const ProcessIdentity& owner,
                          const std::string& timeseries_mode, std::string& why_not) {
  const std::string dir = store.job_dir(job.id);
  std::optional<nlohmann::json> summary;
  try {
    summary = read_summary(dir);
  } catch (const std::exception& e) {
    why_not = e.what();
    return false;
  }
  if (!summary) {
    why_not = "no summary.json";
    return false;
  }
  if (summary->contains("scene") && (*summary)["scene"].is_object()) {
    nlohmann::json scene = (*summary)["scene"];
    normalize_scene(scene);
    const std::string id = job_id(scene);
    if (id != job.id) {
      why_not = "summary.json is for another scene (job " + id + ")";
      return false;
    }
  }
  const Timeseries ts = timeseries_mode == "none" ? Timeseries{} : read_timeseries(dir + "/" + job_files::timeseries);
  if (!store.finish_done(job, owner, *summary, ts, timeseries_mode)) {
    why_not = "the job is no longer held by this campaign process";
    return false;
  }
  return true;
}

std::string release_refused_checkpoint(Store& store, const ClaimedJob& job, const ProcessIdentity& owner, int exit_code) {
  const std::string dir = store.job_dir(job.id);
  const std::string reason = log_tail(dir + "/" + job_files::stderr_log);
  std::error_code ignored;
  fs::remove(dir + "/" + job_files::checkpoint, ignored);
  store.release(job, owner, "checkpoint_refused", exit_code, reason);
  return reason.substr(reason.rfind('\n') + 1);
}

}  // namespace grains::campaign
