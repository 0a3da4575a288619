#include "campaign/slurm.hpp"

#include <filesystem>
#include <fstream>
#include <ostream>
#include <regex>
#include <cstdlib>
#include <set>
#include <sstream>

#include "campaign/job_directory.hpp"
#include "campaign/job_outputs.hpp"
#include "campaign/job_process.hpp"
#include "campaign/sqlite_db.hpp"
#include "core/error.hpp"
#include "io/checkpoint.hpp"

namespace grains::campaign {

namespace fs = std::filesystem;

namespace {

constexpr const char* kOwnerPrefix = "slurm:";

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string first_line(const std::string& s) {
  const auto nl = s.find('\n');
  return nl == std::string::npos ? s : s.substr(0, nl);
}

std::string command_error(const std::string& what, const CommandResult& r) {
  std::string msg = what + " failed (" + r.status.describe() + ")";
  const std::string text = r.err.empty() ? r.out : r.err;
  if (!text.empty()) msg += ": " + text.substr(0, 2000);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  return msg;
}

// MaxArraySize of the cluster (array indices 0 .. MaxArraySize - 1), 1001 when it cannot be read.
std::size_t max_array_size() {
  try {
    const CommandResult r = run_command({"scontrol", "show", "config"});
    if (!r.ok()) return 1001;
    std::istringstream in(r.out);
    std::string line;
    static const std::regex re(R"(^\s*MaxArraySize\s*=\s*(\d+))");
    std::smatch m;
    while (std::getline(in, line))
      if (std::regex_search(line, m, re)) return std::max<std::size_t>(1, std::stoul(m[1]));
  } catch (const std::exception&) {
  }
  return 1001;
}

// The exit status the task recorded for this job, when the record is that task's.
std::optional<TaskExit> read_exit_status(const std::string& dir, const std::string& task) {
  std::ifstream in(dir + "/" + job_files::exit_status);
  std::stringstream text;
  text << in.rdbuf();
  return parse_task_exit(text.str(), task);
}

void write_text(const std::string& path, const std::string& text) { write_file_atomically(path, text); }

}  // namespace

long slurm_time_seconds(const std::string& text) {
  // sbatch --time: "MM", "MM:SS", "HH:MM:SS", "D-HH", "D-HH:MM", "D-HH:MM:SS".
  static const std::regex re(R"(^(?:(\d+)-(\d+)(?::(\d+)(?::(\d+))?)?|(\d+)(?::(\d+)(?::(\d+))?)?)$)");
  std::smatch m;
  if (!std::regex_match(text, m, re))
    throw InputError("--time '" + text + "': allowed: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS (sbatch --time)");
  auto n = [&](int k) { return m[k].matched ? std::stol(m[k]) : 0L; };
  if (m[1].matched) return ((n(1) * 24 + n(2)) * 60 + n(3)) * 60 + n(4);
  if (m[7].matched) return (n(5) * 60 + n(6)) * 60 + n(7);  // HH:MM:SS
  if (m[6].matched) return n(5) * 60 + n(6);                  // MM:SS
  return n(5) * 60;                                           // MM
}

ProcessIdentity slurm_owner(long array_job_id, int task) {
  return {kOwnerPrefix + std::to_string(array_job_id) + "_" + std::to_string(task), array_job_id, std::to_string(task)};
}

bool is_slurm_owner(const ProcessIdentity& owner) { return owner.host.rfind(kOwnerPrefix, 0) == 0; }

std::string slurm_stops_dir(const std::string& jobs_dir) { return jobs_dir + "/slurm/stops"; }

std::optional<std::string> read_task_stop(const std::string& stops_dir, const std::string& task) {
  std::ifstream in(stops_dir + "/" + task);
  std::string signal;
  if (!in || !(in >> signal)) return std::nullopt;
  return signal;
}

std::string slurm_batch_script(const std::string& campaign, const std::string& tasks_file, const std::string& jobs_dir,
                               const std::string& points_dir, const std::string& stops_dir, const std::string& log_pattern,
                               std::size_t tasks, const SlurmOptions& o) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# Written by `grains campaign submit` for campaign " << campaign << ". Each array task runs the jobs on its\n"
    << "# line of " << tasks_file << " one after the other with `grains run`, in their job\n"
    << "# directories (a fresh run from its state point's scene in " << points_dir << " with its seed, an\n"
    << "# interrupted one from its checkpoint). It never opens the store: `grains campaign collect`\n"
    << "# ingests what the runs leave.\n"
    << "#SBATCH --job-name=grains-" << campaign << "\n"
    << "#SBATCH --array=0-" << (tasks - 1);
  if (o.max_running > 0) s << "%" << o.max_running;
  s << "\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=" << o.threads_per_job << "\n";
  if (!o.time_limit.empty()) s << "#SBATCH --time=" << o.time_limit << "\n";
  if (!o.partition.empty()) s << "#SBATCH --partition=" << o.partition << "\n";
  if (!o.account.empty()) s << "#SBATCH --account=" << o.account << "\n";
  // SIGUSR1 to this shell before the time limit (a signal of its own, so the record tells it from
  // scancel's SIGTERM); it passes SIGTERM on, and grains run checkpoints.
  s << "#SBATCH --signal=B:USR1@" << o.signal_seconds << "\n"
    << "#SBATCH --output=" << log_pattern << "\n"
    << "#SBATCH --open-mode=append\n";
  for (const std::string& a : o.sbatch_args) s << "#SBATCH " << a << "\n";
  s << "set -u\n"
    << "GRAINS=" << shell_quote(o.executable) << "\n"
    << "JOBS=" << shell_quote(jobs_dir) << "\n"
    << "POINTS=" << shell_quote(points_dir) << "\n"
    << "TASKS=" << shell_quote(tasks_file) << "\n"
    << "STOPS=" << shell_quote(stops_dir) << "\n"
    << "TASK=${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\n"
    << "entries=$(sed -n \"$(( SLURM_ARRAY_TASK_ID + 1 ))p\" \"$TASKS\")\n"
    << "rm -f \"$STOPS/$TASK\"   # a record of an earlier attempt of this task (requeued) is not this one's\n"
    << "child=\n"
    << "stop=0\n"
    << "signal=\n"
    << "on_signal() { stop=1; signal=${signal:-$1}; if [ -n \"$child\" ]; then kill -TERM \"$child\" 2>/dev/null; fi; }\n"
    << "trap 'on_signal USR1' USR1   # the time-limit warning (sbatch --signal)\n"
    << "trap 'on_signal TERM' TERM\n"
    << "trap 'on_signal INT' INT\n"
    << "for entry in $entries; do   # job id:seed:state point\n"
    << "  [ \"$stop\" = 1 ] && break\n"
    << "  IFS=: read -r id seed point <<< \"$entry\"\n"
    << "  dir=\"$JOBS/$id\"\n"
    << "  [ -f \"$dir/" << job_files::summary << "\" ] && continue   # finished (collect ingests it)\n"
    << "  mkdir -p \"$dir\"\n"
    << "  if [ -f \"$dir/" << job_files::checkpoint << "\" ] && [ -f \"$dir/" << job_files::scene
    << "\" ]; then set -- --resume \"$dir\"\n"
    << "  else rm -f \"$dir/" << job_files::timeseries << "\" \"$dir/" << job_files::progress
    << "\"; set -- \"$POINTS/$point.json\" --seed \"$seed\" --out \"$dir\"; fi\n"
    << "  echo \"$(date -u +%Y-%m-%dT%H:%M:%SZ) task $TASK: job $id ($1)\"\n"
    << "  \"$GRAINS\" run \"$@\" --threads " << o.threads_per_job << " --quiet --progress-file \"$dir/"
    << job_files::progress << "\" --checkpoint-minutes " << o.checkpoint_minutes << " > \"$dir/" << job_files::stdout_log
    << "\" 2> \"$dir/" << job_files::stderr_log << "\" &\n"
    << "  child=$!\n"
    << "  [ \"$stop\" = 1 ] && kill -TERM \"$child\" 2>/dev/null   # a signal before child was set\n"
    << "  # A trapped signal ends wait early (status 128 + signal); wait again until the run has\n"
    << "  # ended, then once more: bash keeps a reaped child's status for it.\n"
    << "  while :; do wait \"$child\"; rc=$?; kill -0 \"$child\" 2>/dev/null || break; done\n"
    << "  wait \"$child\" 2>/dev/null; last=$?; [ \"$last\" != 127 ] && rc=$last\n"
    << "  child=\n"
    << "  echo \"$rc $TASK${signal:+ $signal}\" > \"$dir/" << job_files::exit_status << ".tmp\" && mv -f \"$dir/" << job_files::exit_status
    << ".tmp\" \"$dir/" << job_files::exit_status << "\"\n"
    << "  echo \"$(date -u +%Y-%m-%dT%H:%M:%SZ) task $TASK: job $id exit status $rc\"\n"
    << "done\n"
    << "# A task a signal stopped says which, for the jobs of its line it did not reach.\n"
    << "if [ \"$stop\" = 1 ]; then\n"
    << "  mkdir -p \"$STOPS\" && echo \"$signal\" > \"$STOPS/$TASK.tmp\" && mv -f \"$STOPS/$TASK.tmp\" \"$STOPS/$TASK\"\n"
    << "  echo \"$(date -u +%Y-%m-%dT%H:%M:%SZ) task $TASK: stopped by SIG$signal\"\n"
    << "fi\n";
  return s.str();
}

std::map<std::pair<long, int>, std::string> slurm_queue() {
  const CommandResult r = run_command({"squeue", "--me", "--noheader", "--array", "--format=%F|%K|%T"});
  if (!r.ok()) throw std::runtime_error(command_error("squeue", r));
  std::map<std::pair<long, int>, std::string> out;
  std::istringstream in(r.out);
  std::string line;
  while (std::getline(in, line)) {
    const auto a = line.find('|'), b = line.rfind('|');
    if (a == std::string::npos || b == a) continue;
    try {
      const long job = std::stol(line.substr(0, a));
      const int task = std::stoi(line.substr(a + 1, b - a - 1));
      out[{job, task}] = line.substr(b + 1);
    } catch (const std::exception&) {  // not an array task ("N/A")
    }
  }
  return out;
}

bool slurm_state_final(const std::string& state) {
  return !state.empty() && state != "RUNNING" && state != "PENDING" && state != "COMPLETING";
}

std::string slurm_state_cause(const std::string& state) {
  static const std::map<std::string, std::string> causes = {
      {"CANCELLED", "scancel"},       {"TIMEOUT", "time limit"},       {"DEADLINE", "deadline"},
      {"PREEMPTED", "preemption"},    {"NODE_FAIL", "node failure"},   {"BOOT_FAIL", "node failure"},
      {"OUT_OF_MEMORY", "memory limit"}};
  const auto c = causes.find(state);
  return c == causes.end() ? "" : c->second;
}

std::optional<TaskExit> parse_task_exit(const std::string& text, const std::string& task) {
  std::istringstream in(text);
  TaskExit e;
  std::string by;
  if (!(in >> e.rc >> by) || by != task) return std::nullopt;
  in >> e.signal;  // absent in a record without a signal (and in those of grains before USR1)
  return e;
}

std::string slurm_stop_cause(const std::string& state, const std::string& task_signal) {
  const std::string cause = slurm_state_cause(state);
  if (!cause.empty()) return cause + "; sacct: " + state;
  if (task_signal == "USR1")
    return "time limit: the task had its warning signal, sbatch --signal=B:USR1" + (state.empty() ? "" : "; sacct: " + state);
  return "";
}

std::string slurm_unrecorded_note(const std::string& task, const std::optional<std::string>& task_stop,
                                  const std::string& state) {
  const std::string sacct = state.empty() ? "" : "; sacct: " + state;
  if (task_stop) {
    const std::string known = slurm_stop_cause(state, *task_stop);
    return "SLURM task " + task + " stopped before it reached this job (" +
           (known.empty() ? "SIG" + *task_stop + " to the task" + sacct : known) + ")";
  }
  const std::string known = slurm_stop_cause(state, "");
  return "SLURM task " + task + " ended before this run did (" +
         (known.empty() ? "time limit, scancel or node failure" + sacct : known) + ")";
}

std::optional<std::map<std::pair<long, int>, std::string>> slurm_accounting(const std::vector<long>& ids) {
  if (ids.empty()) return std::map<std::pair<long, int>, std::string>{};
  std::string list;
  for (long id : ids) {
    if (!list.empty()) list += ',';
    list += std::to_string(id);
  }
  CommandResult r;
  try {
    r = run_command({"sacct", "--noheader", "--parsable2", "--allocations", "--jobs=" + list, "--format=JobID,State"});
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (!r.ok() || r.err.find("disabled") != std::string::npos) return std::nullopt;
  std::map<std::pair<long, int>, std::string> out;
  std::istringstream in(r.out);
  std::string line;
  static const std::regex re(R"(^(\d+)_(\d+)\|(\S+))");
  std::smatch m;
  while (std::getline(in, line))
    if (std::regex_search(line, m, re)) out[{std::stol(m[1]), std::stoi(m[2])}] = m[3];
  return out;
}

CollectReport collect_from_slurm(Store& store, const CampaignSpec& spec, std::ostream* log) {
  CollectReport rep;
  std::set<std::string> unfinished;
  for (const JobRow& r : store.unfinished_jobs(spec.name)) unfinished.insert(r.id);
  std::vector<HeldJob> held;
  for (HeldJob& h : store.held_jobs())
    if (is_slurm_owner(h.owner) && unfinished.count(h.id)) held.push_back(std::move(h));
  if (held.empty()) return rep;
  const auto queue = slurm_queue();  // before any directory is read: a task it lists may still be writing
  const auto runs = store.open_runs();
  const std::string stops_dir = slurm_stops_dir(fs::absolute(store.jobs_dir()).lexically_normal().string());
  // sacct's final state of a task that left the queue, asked once and only when one did: it says
  // which of time limit, scancel, node failure or memory ended it ("" without accounting).
  bool asked = false;
  std::optional<std::map<std::pair<long, int>, std::string>> accounting;
  auto final_state = [&](const HeldJob& h) -> std::string {
    if (!asked) {
      asked = true;
      std::set<long> arrays;
      for (const HeldJob& x : held) arrays.insert(x.owner.pid);
      accounting = slurm_accounting(std::vector<long>(arrays.begin(), arrays.end()));
    }
    if (!accounting) return "";
    const auto a = accounting->find({h.owner.pid, std::atoi(h.owner.start.c_str())});
    return a != accounting->end() && slurm_state_final(a->second) ? a->second : "";
  };
  // Each job's change is its own (nested) transaction; batches of them are committed together,
  // so 10^5 jobs cost a few commits, and a collect that stops half-way loses no job's state.
  // Interruptions (the common case after a time limit or scancel) go in bulk.
  std::optional<Transaction> batch;
  std::size_t in_batch = 0;
  std::vector<Store::InterruptedRun> interrupted;
  for (const HeldJob& h : held) {
    const auto run = runs.find(h.id);
    if (run == runs.end()) continue;
    if (!batch) batch.emplace(store.db());
    if (++in_batch == 5000) {
      rep.interrupted += static_cast<int>(store.finish_interrupted(interrupted));
      interrupted.clear();
      batch->commit();
      batch.emplace(store.db());
      in_batch = 0;
    }
    const ClaimedJob job{h.id, run->second.first};
    const bool resumed = run->second.second;
    const std::string dir = store.job_dir(h.id);
    std::string why;
    if (fs::exists(dir + "/" + job_files::summary) && ingest_job_directory(store, job, h.owner, spec.timeseries, why)) {
      ++rep.done;
      continue;
    }
    const auto q = queue.find({h.owner.pid, std::atoi(h.owner.start.c_str())});
    if (q != queue.end()) {
      ++(q->second == "RUNNING" || q->second == "COMPLETING" ? rep.running : rep.queued);
      continue;
    }
    const std::string task = h.owner.host.substr(std::string(kOwnerPrefix).size());
    const std::optional<TaskExit> task_exit = read_exit_status(dir, task);
    // What stopped a run: sacct's state where it names a cause, else the task's warning signal (a
    // task that passed it on and ended by itself reads COMPLETED).
    const std::string state = final_state(h);
    const std::string known = slurm_stop_cause(state, task_exit ? task_exit->signal : "");
    if (!task_exit) {
      interrupted.push_back({job, h.owner, std::nullopt, slurm_unrecorded_note(task, read_task_stop(stops_dir, task), state)});
    } else if (grains::exit_code::is_interrupted(task_exit->rc)) {
      interrupted.push_back({job, h.owner, task_exit->rc,
                             "SLURM task " + task + " stopped it (" +
                                 (!known.empty()   ? known
                                  : state.empty() ? "time limit or scancel"
                                                  : "time limit or scancel; sacct: " + state) +
                                 ")"});
    } else if (resumed && (task_exit->rc == grains::exit_code::checkpoint_refused || task_exit->rc == grains::exit_code::bad_input)) {
      const std::string reason = release_refused_checkpoint(store, job, h.owner, task_exit->rc);
      ++rep.refused_checkpoints;
      if (log) *log << "[collect " << spec.name << "] job " << h.id.substr(0, 12) << ": checkpoint refused (exit code "
                    << task_exit->rc << (reason.empty() ? "" : ": " + reason)
                    << "); the next submit starts it again from its scene\n";
    } else {
      std::string error = task_exit->rc > 128 ? "killed by signal " + std::to_string(task_exit->rc - 128) + " (exit status " + std::to_string(task_exit->rc) + ")"
                                    : "exit code " + std::to_string(task_exit->rc);
      if (task_exit->rc == 0) error += ", but its results cannot be used: " + why;
      // The batch script itself ends with status 0, so only a state with a cause says more.
      error += " (SLURM task " + task + (known.empty() ? "" : ", " + known) + ")";
      const std::string tail = log_tail(dir + "/" + job_files::stderr_log);
      if (!tail.empty()) error += "\n" + tail;
      store.finish_failed(job, h.owner, task_exit->rc, error);
      ++rep.failed;
      if (log) *log << "[collect " << spec.name << "] job " << h.id.substr(0, 12) << " failed: " << first_line(error) << "\n";
    }
  }
  rep.interrupted += static_cast<int>(store.finish_interrupted(interrupted));
  if (batch) batch->commit();
  return rep;
}

SubmitReport submit_to_slurm(Store& store, const CampaignSpec& spec, const SlurmOptions& o, std::ostream& log) {
  SubmitReport rep;
  if (o.jobs_per_task < 1) throw InputError("--jobs-per-task " + std::to_string(o.jobs_per_task) + ": allowed: 1 or more");
  if (!o.time_limit.empty() && slurm_time_seconds(o.time_limit) <= o.signal_seconds)
    throw InputError("--time " + o.time_limit + " is not longer than --signal-seconds " + std::to_string(o.signal_seconds) +
                     ": the runs would get no time before SLURM asks them to checkpoint");
  // The tasks start fresh runs with `grains run POINT --seed S`: a grains without it would fail
  // every task.
  if (capture_output(o.executable, {"run", "--help"}).find("--seed") == std::string::npos)
    throw InputError("--grains " + o.executable + ": this grains has no `grains run --seed`, which the array tasks "
                     "use; allowed: a grains built from this version or later");
  if (!o.dry_run) rep.collected = collect_from_slurm(store, spec, &log);

  std::vector<JobRow> todo;
  for (JobRow& r : store.unfinished_jobs(spec.name))
    if (r.state == job_state::pending || (r.state == job_state::failed && r.attempts < o.max_attempts))
      todo.push_back(std::move(r));
  if (todo.empty()) return rep;

  const std::size_t k = static_cast<std::size_t>(o.jobs_per_task);
  const std::size_t n_tasks = (todo.size() + k - 1) / k;
  const std::size_t per_array = o.dry_run ? n_tasks : std::min(n_tasks, max_array_size());
  const std::string slurm_dir = fs::absolute(store.jobs_dir() + "/slurm").lexically_normal().string();
  const std::string jobs_dir = fs::absolute(store.jobs_dir()).lexically_normal().string();
  fs::create_directories(slurm_dir);

  for (std::size_t first_task = 0; first_task < n_tasks; first_task += per_array) {
    const std::size_t tasks = std::min(per_array, n_tasks - first_task);
    std::vector<Store::TaskJob> jobs;
    std::map<std::string, std::string> points;  // state point -> one of its jobs
    std::ostringstream lines;                   // per task: "job id:seed:state point" ...
    for (std::size_t t = 0; t < tasks; ++t) {
      for (std::size_t j = (first_task + t) * k; j < std::min(todo.size(), (first_task + t + 1) * k); ++j) {
        const JobRow& r = todo[j];
        jobs.push_back({r.id, static_cast<int>(t), can_resume(store.job_dir(r.id))});
        points.emplace(r.state_point_id, r.id);
        lines << (j == (first_task + t) * k ? "" : " ") << r.id << ":" << r.seed << ":" << r.state_point_id;
      }
      lines << "\n";
    }
    // One runnable scene per state point; each run sets its seed (grains run --seed), so a
    // submission writes no file per job.
    auto write_files = [&](const std::string& base) {
      const std::string points_dir = base + ".points";
      fs::create_directories(points_dir);
      for (const auto& [point, job] : points)
        write_text(points_dir + "/" + point + ".json", runnable_scene(store.job_scene(job), o.threads_per_job).dump(2) + "\n");
      write_text(base + ".tasks", lines.str());
      const std::string script =
          slurm_batch_script(spec.name, base + ".tasks", jobs_dir, points_dir, slurm_stops_dir(jobs_dir), base + "_%A_%a.log", tasks, o);
      write_text(base + ".sbatch", script);
    };
    if (o.dry_run) {
      write_files(slurm_dir + "/dry-run");
      rep.scripts.push_back(slurm_dir + "/dry-run.sbatch");
      rep.jobs += jobs.size();
      rep.tasks += tasks;
      continue;
    }
    const long submission = store.new_submission(spec.name, tasks, jobs.size(), "");
    const std::string base = slurm_dir + "/submit-" + std::to_string(submission);
    write_files(base);
    store.db().prepare("UPDATE slurm_submissions SET script = ? WHERE submission = ?").bind(1, base + ".sbatch").bind(2, submission).run();

    // Held until every job is claimed, so no task starts before the store knows it runs.
    const CommandResult sb = run_command({"sbatch", "--parsable", "--hold", base + ".sbatch"});
    long array_job_id = 0;
    try {
      if (!sb.ok()) throw std::runtime_error(command_error("sbatch", sb));
      array_job_id = std::stol(first_line(sb.out).substr(0, first_line(sb.out).find(';')));
    } catch (const std::invalid_argument&) {
      store.drop_submission(submission);
      throw std::runtime_error("sbatch printed no job id: " + sb.out);
    } catch (...) {
      store.drop_submission(submission);
      throw;
    }
    try {
      store.claim_for_submission(submission, array_job_id, jobs, o.max_attempts, &slurm_owner);
    } catch (...) {
      run_command({"scancel", std::to_string(array_job_id)});
      store.drop_submission(submission);
      throw;
    }
    const CommandResult rel = run_command({"scontrol", "release", std::to_string(array_job_id)});
    if (!rel.ok())
      log << "[submit " << spec.name << "] " << command_error("scontrol release " + std::to_string(array_job_id), rel)
          << "; the array stays held until it is released\n";
    rep.array_job_ids.push_back(array_job_id);
    rep.scripts.push_back(base + ".sbatch");
    rep.jobs += jobs.size();
    rep.tasks += tasks;
  }
  return rep;
}

}  // namespace grains::campaign
