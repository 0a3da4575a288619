#pragma once
// A job's directory as both runners use it: the local scheduler (scheduler.hpp) and the SLURM
// back end (slurm.hpp) prepare it the same way before a run and ingest it the same way after.
#include <string>

#include "campaign/process_identity.hpp"
#include "campaign/store.hpp"

namespace grains::campaign {

// Whether a run of the job would continue from DIR/checkpoint.bin (it and DIR/scene.json exist).
bool can_resume(const std::string& job_dir);

// Before a run: the directory exists, the exit status of an earlier run is gone, and unless
// `resume`, so are its outputs and checkpoint, and scene.json is the job's runnable scene with
// `threads` threads. What cannot be removed makes the run fail later, with its error kept.
void prepare_job_directory(Store& store, const std::string& job_id, int threads, bool resume);

// After a run: when DIR/summary.json is complete and is for this job, its results (and time
// series, per `timeseries_mode`) go into the store in one transaction and the job is done.
// Otherwise false, with the reason in why_not (the store is unchanged).
bool ingest_job_directory(Store& store, const ClaimedJob& job, const ProcessIdentity& owner,
                          const std::string& timeseries_mode, std::string& why_not);

// After a resumed run that refused its checkpoint: the checkpoint is removed and the job goes
// back to pending without an attempt, its run closed as checkpoint_refused with the run's
// stderr tail as its error (the next start overwrites stderr.log). Returns the tail's last
// line, the run's own message ("" without one).
std::string release_refused_checkpoint(Store& store, const ClaimedJob& job, const ProcessIdentity& owner, int exit_code);

}  // namespace grains::campaign
