#pragma once
// Inside the store (store.cpp, store_claims.cpp, store_results.cpp), not part of its interface:
// the condition "this job is still held by this owner" every run-ending update applies, and the
// closing of a job's run row.
#include <optional>
#include <string>

#include "campaign/sqlite_db.hpp"
#include "campaign/store.hpp"

namespace grains::campaign::store_detail {

// Appended to "UPDATE jobs SET ..." and "SELECT ... FROM jobs": ?1 job id, ?2..?4 the owner.
inline constexpr const char* kHeldBy =
    " WHERE job_id = ?1 AND state = 'running' AND owner_host = ?2 AND owner_pid = ?3 AND owner_start IS ?4";

inline bool still_held(Database& db, const ClaimedJob& job, const ProcessIdentity& owner) {
  Statement st = db.prepare(std::string("SELECT 1 FROM jobs") + kHeldBy);
  st.bind(1, job.id).bind(2, owner.host).bind(3, owner.pid).bind(4, owner.start);
  return st.step();
}

inline void end_run(Database& db, const ClaimedJob& job, const std::string& outcome, std::optional<int> exit_code,
                    const std::string& error, double now) {
  Statement st = db.prepare("UPDATE job_runs SET outcome = ?, exit_code = ?, error = ?, ended_at = ? "
                            "WHERE job_id = ? AND run = ?");
  st.bind(1, outcome);
  if (exit_code) st.bind(2, *exit_code);
  else st.bind_null(2);
  if (error.empty()) st.bind_null(3);
  else st.bind(3, error);
  st.bind(4, now).bind(5, job.id).bind(6, job.run).run();
}

}  // namespace grains::campaign::store_detail
