// The store's claims on jobs and the life of each run: a campaign process claims a job, records
// its child, and ends the run (done: store_results.cpp; failed, interrupted, released); jobs
// whose holder is gone are taken over; SLURM submissions claim their jobs for their tasks.
#include "campaign/store.hpp"
#include "campaign/store_detail.hpp"

namespace grains::campaign {

using store_detail::end_run;
using store_detail::kHeldBy;

std::optional<ClaimedJob> Store::claim(const std::string& id, const ProcessIdentity& owner, int max_attempts,
                                       bool resumed) {
  const double now = unix_time();
  Transaction tx(db_);
  Statement st = db_.prepare(
      "UPDATE jobs SET state = 'running', owner_host = ?1, owner_pid = ?2, owner_start = ?3, child_pid = NULL, "
      "started_at = coalesce(started_at, ?4), host = ?1 "
      "WHERE job_id = ?5 AND (state = 'pending' OR (state = 'failed' AND attempts < ?6))");
  st.bind(1, owner.host).bind(2, owner.pid).bind(3, owner.start).bind(4, now).bind(5, id).bind(6, max_attempts).run();
  if (db_.changes() != 1) return std::nullopt;
  ClaimedJob job{id, 0};
  Statement next = db_.prepare("SELECT coalesce(max(run), 0) + 1 FROM job_runs WHERE job_id = ?");
  next.bind(1, id);
  next.step();
  job.run = static_cast<int>(next.integer(0));
  db_.prepare(
         "INSERT INTO job_runs(job_id, run, resumed, host, runner_pid, started_at, outcome) "
         "VALUES (?, ?, ?, ?, ?, ?, 'running')")
      .bind(1, id)
      .bind(2, job.run)
      .bind(3, static_cast<std::int64_t>(resumed))
      .bind(4, owner.host)
      .bind(5, owner.pid)
      .bind(6, now)
      .run();
  tx.commit();
  return job;
}

void Store::set_child(const ClaimedJob& job, long child_pid) {
  Transaction tx(db_);
  db_.prepare("UPDATE jobs SET child_pid = ? WHERE job_id = ?").bind(1, child_pid).bind(2, job.id).run();
  db_.prepare("UPDATE job_runs SET child_pid = ? WHERE job_id = ? AND run = ?")
      .bind(1, child_pid)
      .bind(2, job.id)
      .bind(3, job.run)
      .run();
  tx.commit();
}


bool Store::finish_failed(const ClaimedJob& job, const ProcessIdentity& owner, int exit_code, const std::string& error) {
  const double now = unix_time();
  Transaction tx(db_);
  Statement upd = db_.prepare(
      "UPDATE jobs SET state = 'failed', attempts = attempts + 1, ended_at = ?5, error = ?6, "
      "owner_host = NULL, owner_pid = NULL, owner_start = NULL, child_pid = NULL" +
      std::string(kHeldBy));
  upd.bind(1, job.id).bind(2, owner.host).bind(3, owner.pid).bind(4, owner.start).bind(5, now).bind(6, error);
  upd.run();
  if (db_.changes() != 1) return false;
  end_run(db_, job, "failed", exit_code, error, now);
  tx.commit();
  return true;
}

namespace {
// Back to pending without counting an attempt, the run closed with `outcome`; only while `owner`
// still holds the job.
bool back_to_pending(Database& db, const ClaimedJob& job, const ProcessIdentity& owner, const std::string& outcome,
                     std::optional<int> exit_code, const std::string& note) {
  const double now = unix_time();
  Transaction tx(db);
  Statement upd = db.prepare(
      "UPDATE jobs SET state = 'pending', owner_host = NULL, owner_pid = NULL, owner_start = NULL, child_pid = NULL" +
      std::string(kHeldBy));
  upd.bind(1, job.id).bind(2, owner.host).bind(3, owner.pid).bind(4, owner.start).run();
  if (db.changes() != 1) return false;
  end_run(db, job, outcome, exit_code, note, now);
  tx.commit();
  return true;
}
}  // namespace

bool Store::finish_interrupted(const ClaimedJob& job, const ProcessIdentity& owner, std::optional<int> exit_code,
                               const std::string& note) {
  return back_to_pending(db_, job, owner, "interrupted", exit_code, note);
}

std::optional<ClaimedJob> Store::open_run(const std::string& id, bool* resumed) {
  Statement st = db_.prepare(
      "SELECT run, resumed FROM job_runs WHERE job_id = ? AND outcome = 'running' ORDER BY run DESC LIMIT 1");
  st.bind(1, id);
  if (!st.step()) return std::nullopt;
  if (resumed) *resumed = st.integer(1) != 0;
  return ClaimedJob{id, static_cast<int>(st.integer(0))};
}

std::map<std::string, std::pair<int, bool>> Store::open_runs() {
  std::map<std::string, std::pair<int, bool>> out;
  Statement st = db_.prepare("SELECT job_id, run, resumed FROM job_runs WHERE outcome = 'running' ORDER BY job_id, run");
  while (st.step()) out[st.text(0)] = {static_cast<int>(st.integer(1)), st.integer(2) != 0};  // the last run wins
  return out;
}

std::size_t Store::finish_interrupted(const std::vector<InterruptedRun>& runs) {
  const double now = unix_time();
  std::size_t n = 0;
  Transaction tx(db_);
  Statement upd = db_.prepare(
      "UPDATE jobs SET state = 'pending', owner_host = NULL, owner_pid = NULL, owner_start = NULL, child_pid = NULL" +
      std::string(kHeldBy));
  Statement end = db_.prepare("UPDATE job_runs SET outcome = 'interrupted', exit_code = ?, error = ?, ended_at = ? "
                              "WHERE job_id = ? AND run = ?");
  for (const InterruptedRun& r : runs) {
    upd.bind(1, r.job.id).bind(2, r.owner.host).bind(3, r.owner.pid).bind(4, r.owner.start).run();
    if (db_.changes() != 1) continue;
    ++n;
    if (r.exit_code) end.bind(1, *r.exit_code);
    else end.bind_null(1);
    if (r.note.empty()) end.bind_null(2);
    else end.bind(2, r.note);
    end.bind(3, now).bind(4, r.job.id).bind(5, r.job.run).run();
  }
  tx.commit();
  return n;
}

long Store::new_submission(const std::string& campaign, std::size_t tasks, std::size_t jobs, const std::string& script) {
  Transaction tx(db_);
  db_.prepare("INSERT INTO slurm_submissions(campaign, tasks, jobs, script, submitted_at) VALUES (?, ?, ?, ?, ?)")
      .bind(1, campaign)
      .bind(2, static_cast<std::int64_t>(tasks))
      .bind(3, static_cast<std::int64_t>(jobs))
      .bind(4, script)
      .bind(5, unix_time())
      .run();
  const long id = static_cast<long>(db_.scalar_integer("SELECT last_insert_rowid()"));
  tx.commit();
  return id;
}

void Store::claim_for_submission(long submission, long array_job_id, const std::vector<TaskJob>& jobs, int max_attempts,
                                 ProcessIdentity (*owner_of)(long, int)) {
  const double now = unix_time();
  Transaction tx(db_);
  db_.prepare("UPDATE slurm_submissions SET array_job_id = ?, submitted_at = ? WHERE submission = ?")
      .bind(1, static_cast<std::int64_t>(array_job_id))
      .bind(2, now)
      .bind(3, static_cast<std::int64_t>(submission))
      .run();
  Statement claim = db_.prepare(
      "UPDATE jobs SET state = 'running', owner_host = ?1, owner_pid = ?2, owner_start = ?3, child_pid = NULL, "
      "started_at = coalesce(started_at, ?4), host = ?1 "
      "WHERE job_id = ?5 AND (state = 'pending' OR (state = 'failed' AND attempts < ?6))");
  Statement next = db_.prepare("SELECT coalesce(max(run), 0) + 1 FROM job_runs WHERE job_id = ?");
  Statement run = db_.prepare(
      "INSERT INTO job_runs(job_id, run, resumed, host, runner_pid, started_at, outcome) VALUES (?, ?, ?, ?, ?, ?, 'running')");
  Statement task = db_.prepare("INSERT INTO slurm_tasks(submission, job_id, task) VALUES (?, ?, ?)");
  for (const TaskJob& j : jobs) {
    const ProcessIdentity owner = owner_of(array_job_id, j.task);
    claim.bind(1, owner.host).bind(2, owner.pid).bind(3, owner.start).bind(4, now).bind(5, j.id).bind(6, max_attempts).run();
    if (db_.changes() != 1)
      throw std::runtime_error("job " + j.id + " is no longer pending in " + path_ + " (another campaign process took it)");
    next.bind(1, j.id);
    next.step();
    const std::int64_t n = next.integer(0);
    next.reset();
    run.bind(1, j.id).bind(2, n).bind(3, static_cast<std::int64_t>(j.resumed)).bind(4, owner.host).bind(5, owner.pid)
        .bind(6, now).run();
    task.bind(1, static_cast<std::int64_t>(submission)).bind(2, j.id).bind(3, j.task).run();
  }
  tx.commit();
}

void Store::drop_submission(long submission) {
  Transaction tx(db_);
  db_.prepare("DELETE FROM slurm_tasks WHERE submission = ?").bind(1, static_cast<std::int64_t>(submission)).run();
  db_.prepare("DELETE FROM slurm_submissions WHERE submission = ?").bind(1, static_cast<std::int64_t>(submission)).run();
  tx.commit();
}

std::vector<HeldJob> Store::held_jobs() {
  std::vector<HeldJob> out;
  Statement st = db_.prepare(
      "SELECT job_id, owner_host, owner_pid, owner_start, child_pid FROM jobs WHERE state = 'running'");
  while (st.step()) {
    HeldJob h;
    h.id = st.text(0);
    h.owner.host = st.text(1);
    h.owner.pid = static_cast<long>(st.integer(2));
    h.owner.start = st.text(3);
    h.child_pid = static_cast<long>(st.integer(4));
    out.push_back(std::move(h));
  }
  return out;
}

std::optional<ClaimedJob> Store::take_over(const HeldJob& held, const ProcessIdentity& owner) {
  Transaction tx(db_);
  Statement upd = db_.prepare(
      "UPDATE jobs SET owner_host = ?5, owner_pid = ?6, owner_start = ?7, child_pid = NULL" + std::string(kHeldBy));
  upd.bind(1, held.id).bind(2, held.owner.host).bind(3, held.owner.pid).bind(4, held.owner.start);
  upd.bind(5, owner.host).bind(6, owner.pid).bind(7, owner.start).run();
  if (db_.changes() != 1) return std::nullopt;
  Statement run = db_.prepare("SELECT max(run) FROM job_runs WHERE job_id = ? AND outcome = 'running'");
  run.bind(1, held.id);
  ClaimedJob job{held.id, 0};
  if (run.step() && !run.is_null(0)) {
    job.run = static_cast<int>(run.integer(0));
  } else {  // claimed before its run row existed (older store): open one
    Statement next = db_.prepare("SELECT coalesce(max(run), 0) + 1 FROM job_runs WHERE job_id = ?");
    next.bind(1, held.id);
    next.step();
    job.run = static_cast<int>(next.integer(0));
    db_.prepare("INSERT INTO job_runs(job_id, run, resumed, host, runner_pid, started_at, outcome) "
                "VALUES (?, ?, 0, ?, ?, ?, 'running')")
        .bind(1, held.id)
        .bind(2, job.run)
        .bind(3, held.owner.host)
        .bind(4, held.owner.pid)
        .bind(5, unix_time())
        .run();
  }
  // Other runs left open by the same crash are closed as abandoned.
  db_.prepare("UPDATE job_runs SET outcome = 'abandoned', ended_at = ? WHERE job_id = ? AND outcome = 'running' AND run != ?")
      .bind(1, unix_time())
      .bind(2, held.id)
      .bind(3, job.run)
      .run();
  tx.commit();
  return job;
}

void Store::release(const ClaimedJob& job, const ProcessIdentity& owner, const std::string& outcome,
                    std::optional<int> exit_code, const std::string& note) {
  back_to_pending(db_, job, owner, outcome, exit_code, note);
}

}  // namespace grains::campaign
