#include "campaign/store.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <set>

#include "campaign/job_identity.hpp"
#include "campaign/store_schema.hpp"
#include "observables/profiles.hpp"
#include "version.hpp"

namespace grains::campaign {

namespace {

bool is_integer_text(const std::string& s) {
  std::size_t k = (s[0] == '-' || s[0] == '+') ? 1 : 0;
  if (k == s.size() || s.size() > 18) return false;
  for (; k < s.size(); ++k)
    if (!std::isdigit(static_cast<unsigned char>(s[k]))) return false;
  return true;
}

void bind_cell(Statement& st, int i, const std::string& cell) {
  if (cell.empty()) {
    st.bind_null(i);
  } else if (is_integer_text(cell)) {
    st.bind(i, static_cast<std::int64_t>(std::stoll(cell)));
  } else {
    char* end = nullptr;
    const double v = std::strtod(cell.c_str(), &end);
    if (end && *end == '\0') st.bind(i, v);
    else st.bind(i, cell);
  }
}

void bind_json_number(Statement& st, int i, const nlohmann::json* v) {
  if (!v || v->is_null()) st.bind_null(i);
  else if (v->is_boolean()) st.bind(i, static_cast<std::int64_t>(v->get<bool>()));
  else if (v->is_number_integer() || v->is_number_unsigned()) st.bind(i, v->get<std::int64_t>());
  else if (v->is_number()) st.bind(i, v->get<double>());
  else st.bind(i, v->dump());
}

const nlohmann::json* member(const nlohmann::json& o, const char* key) {
  const auto it = o.find(key);
  return it == o.end() ? nullptr : &*it;
}

std::string quote_identifier(const std::string& s) { return "\"" + s + "\""; }

JobRow read_job_row(Statement& st) {
  // columns: job_id, state_point_id, seed, state, attempts, parameters, error
  JobRow r;
  r.id = st.text(0);
  r.state_point_id = st.text(1);
  r.seed = static_cast<std::uint64_t>(st.integer(2));
  r.state = st.text(3);
  r.attempts = static_cast<int>(st.integer(4));
  r.parameters = nlohmann::json::parse(st.text(5), nullptr, false);
  if (!st.is_null(6)) r.error = st.text(6);
  return r;
}

constexpr const char* kJobColumns =
    "j.job_id, j.state_point_id, j.seed, j.state, j.attempts, sp.parameters, j.error";

}  // namespace

std::string point_text(const JobRow& row) {
  std::string s;
  if (row.parameters.is_object())
    for (const auto& [path, v] : row.parameters.items()) {
      const std::size_t dot = path.rfind('.');
      s += (s.empty() ? "" : " ") + (dot == std::string::npos ? path : path.substr(dot + 1)) + "=" + v.dump();
    }
  return s + (s.empty() ? "" : " ") + "seed=" + std::to_string(row.seed);
}

std::string timeseries_column_name(const std::string& header) {
  std::string s;
  for (char c : header) {
    const unsigned char u = static_cast<unsigned char>(c);
    s += std::isalnum(u) ? static_cast<char>(std::tolower(u)) : '_';
  }
  if (s.empty() || std::isdigit(static_cast<unsigned char>(s[0])) || s == "job_id" || s == "row") s = "c_" + s;
  return s;
}

namespace {
// The database's directory is made before SQLite opens the file.
const std::string& with_directory(const std::string& path, Store::Access access) {
  const std::filesystem::path p(path);
  if (access == Store::Access::Write && p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  return path;
}
}  // namespace

Store::Store(const std::string& path, Access access)
    : path_(path),
      db_(with_directory(path, access), access == Access::Write ? Database::Mode::Create : Database::Mode::ReadOnly) {
  if (access == Access::Write) {
    // WAL lets readers (status, query) work while the campaign writes; some file systems
    // (network mounts) cannot do it, and SQLite then keeps its rollback journal.
    const std::string mode = db_.set_journal_mode_wal();
    if (mode == "wal") db_.exec("PRAGMA synchronous=NORMAL");
    db_.exec("PRAGMA foreign_keys=ON");
    // A page cache that holds the store of a 10^5-job campaign (about 70 MB): submitting,
    // collecting and registering touch every job, and SQLite's default 2 MB made that
    // superlinear (bench/campaign_scale.py).
    db_.exec("PRAGMA cache_size=-65536");
    create_schema();
  } else {
    const auto version = db_.scalar_text("SELECT value FROM meta WHERE key = 'schema_version'");
    if (!version) throw std::runtime_error(path + " is not a grains campaign store (no meta.schema_version)");
  }
}

void Store::create_schema() {
  // IMMEDIATE: the write lock up front, so that two processes creating one store wait for each
  // other (a deferred transaction that upgrades later is answered SQLITE_BUSY without waiting).
  Transaction tx(db_, true);
  db_.exec(kStoreSchemaSql);
  const auto version = db_.scalar_text("SELECT value FROM meta WHERE key = 'schema_version'");
  if (!version) {
    Statement st = db_.prepare("INSERT INTO meta(key, value) VALUES ('schema_version', ?), ('created_by', ?)");
    st.bind(1, std::to_string(kStoreSchemaVersion)).bind(2, std::string(kGitVersion)).run();
  } else if (std::stoi(*version) > kStoreSchemaVersion) {
    throw std::runtime_error(path_ + " has store schema version " + *version + ", newer than this grains (" +
                             std::to_string(kStoreSchemaVersion) + "); use a newer grains");
  }
  // Migrations from older versions go here, each in this transaction.
  tx.commit();
}

std::string Store::jobs_dir() const {
  std::filesystem::path p(path_);
  if (p.extension() == ".sqlite" || p.extension() == ".db") p.replace_extension("");
  return p.string() + ".jobs";
}

RegisterReport Store::register_campaign(const CampaignSpec& spec, const std::vector<Job>& jobs) {
  return register_jobs(spec, [&](const std::function<void(Job&&)>& add) {
    for (const Job& j : jobs) add(Job(j));
  });
}

RegisterReport Store::register_campaign(const CampaignSpec& spec) {
  return register_jobs(spec, [&](const std::function<void(Job&&)>& add) { for_each_job(spec, add); });
}

RegisterReport Store::register_jobs(const CampaignSpec& spec,
                                    const std::function<void(const std::function<void(Job&&)>&)>& jobs) {
  RegisterReport report;
  const double now = unix_time();
  Transaction tx(db_);
  db_.prepare(
         "INSERT INTO campaigns(name, spec, code_version, created_at, updated_at) VALUES (?1, ?2, ?3, ?4, ?4) "
         "ON CONFLICT(name) DO UPDATE SET spec = excluded.spec, code_version = excluded.code_version, "
         "updated_at = excluded.updated_at")
      .bind(1, spec.name)
      .bind(2, spec.document.dump())
      .bind(3, std::string(kGitVersion))
      .bind(4, now)
      .run();
  Statement add_point = db_.prepare(
      "INSERT OR IGNORE INTO state_points(state_point_id, scene, parameters) VALUES (?, ?, ?)");
  Statement add_job = db_.prepare(
      "INSERT OR IGNORE INTO jobs(job_id, state_point_id, seed, created_at) VALUES (?, ?, ?, ?)");
  db_.prepare("DELETE FROM campaign_jobs WHERE campaign = ?").bind(1, spec.name).run();
  Statement link = db_.prepare("INSERT INTO campaign_jobs(campaign, job_id, position) VALUES (?, ?, ?)");
  std::set<std::string> points;
  jobs([&](Job&& job) {
    ++report.jobs;
    if (points.insert(job.state_point_id).second) {
      nlohmann::json scene = job.scene;
      scene["particles"].erase("seed");
      add_point.bind(1, job.state_point_id).bind(2, canonical_dump(scene)).bind(3, job.parameters.dump()).run();
    }
    add_job.bind(1, job.id).bind(2, job.state_point_id).bind(3, static_cast<std::int64_t>(job.seed)).bind(4, now).run();
    report.added += static_cast<std::size_t>(db_.changes());
    link.bind(1, spec.name).bind(2, job.id).bind(3, job.position).run();
  });
  tx.commit();
  return report;
}

std::vector<std::string> Store::campaign_names() {
  std::vector<std::string> out;
  Statement st = db_.prepare("SELECT name FROM campaigns ORDER BY created_at, name");
  while (st.step()) out.push_back(st.text(0));
  return out;
}

std::optional<nlohmann::json> Store::campaign_spec(const std::string& name) {
  Statement st = db_.prepare("SELECT spec FROM campaigns WHERE name = ?");
  st.bind(1, name);
  if (!st.step()) return std::nullopt;
  return nlohmann::json::parse(st.text(0));
}

std::vector<JobRow> Store::unfinished_jobs(const std::string& campaign) {
  std::vector<JobRow> out;
  Statement st = db_.prepare(std::string("SELECT ") + kJobColumns +
                             " FROM campaign_jobs c JOIN jobs j ON j.job_id = c.job_id "
                             "JOIN state_points sp ON sp.state_point_id = j.state_point_id "
                             "WHERE c.campaign = ? AND j.state != 'done' ORDER BY c.position");
  st.bind(1, campaign);
  while (st.step()) out.push_back(read_job_row(st));
  return out;
}

std::map<std::string, nlohmann::json> Store::unfinished_state_points(const std::string& campaign) {
  std::map<std::string, nlohmann::json> out;
  Statement st = db_.prepare(
      "SELECT state_point_id, scene FROM state_points WHERE state_point_id IN "
      "(SELECT j.state_point_id FROM campaign_jobs c JOIN jobs j ON j.job_id = c.job_id "
      "WHERE c.campaign = ? AND j.state != 'done')");
  st.bind(1, campaign);
  while (st.step()) out[st.text(0)] = nlohmann::json::parse(st.text(1));
  return out;
}

std::optional<JobRow> Store::job(const std::string& id) {
  Statement st = db_.prepare(std::string("SELECT ") + kJobColumns +
                             " FROM jobs j JOIN state_points sp ON sp.state_point_id = j.state_point_id "
                             "WHERE j.job_id = ?");
  st.bind(1, id);
  if (!st.step()) return std::nullopt;
  return read_job_row(st);
}

nlohmann::json Store::job_scene(const std::string& id) {
  Statement st = db_.prepare("SELECT scene FROM job_scenes WHERE job_id = ?");
  st.bind(1, id);
  if (!st.step()) throw std::runtime_error("no job " + id + " in " + path_);
  return nlohmann::json::parse(st.text(0));
}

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

namespace {
constexpr const char* kHeldBy =
    " WHERE job_id = ?1 AND state = 'running' AND owner_host = ?2 AND owner_pid = ?3 AND owner_start IS ?4";

bool still_held(Database& db, const ClaimedJob& job, const ProcessIdentity& owner) {
  Statement st = db.prepare(std::string("SELECT 1 FROM jobs") + kHeldBy);
  st.bind(1, job.id).bind(2, owner.host).bind(3, owner.pid).bind(4, owner.start);
  return st.step();
}

void end_run(Database& db, const ClaimedJob& job, const std::string& outcome, std::optional<int> exit_code,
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
}  // namespace

void Store::ensure_timeseries_columns(const std::vector<std::string>& names) {
  // Read inside the transaction: a rolled-back ALTER TABLE must not be remembered.
  timeseries_columns_.clear();
  Statement cols = db_.prepare("SELECT name FROM pragma_table_info('timeseries')");
  while (cols.step()) timeseries_columns_.push_back(cols.text(0));
  for (const std::string& n : names)
    if (std::find(timeseries_columns_.begin(), timeseries_columns_.end(), n) == timeseries_columns_.end()) {
      db_.exec("ALTER TABLE timeseries ADD COLUMN " + quote_identifier(n));
      timeseries_columns_.push_back(n);
    }
}

bool Store::finish_done(const ClaimedJob& job, const ProcessIdentity& owner, const nlohmann::json& summary,
                        const Timeseries& timeseries, const std::string& timeseries_mode) {
  const double now = unix_time();
  Transaction tx(db_);
  if (!still_held(db_, job, owner)) return false;

  // Every object with a "mean" is a steady-state quantity.
  Statement add = db_.prepare(
      "INSERT OR REPLACE INTO results(job_id, quantity, mean, stderr, effective_samples, correlation_strain, converged, derived) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  auto insert = [&](const std::string& q, const nlohmann::json& e, bool derived) {
    add.bind(1, job.id).bind(2, q);
    bind_json_number(add, 3, member(e, "mean"));
    bind_json_number(add, 4, member(e, "stderr"));
    bind_json_number(add, 5, member(e, "effective_samples"));
    bind_json_number(add, 6, member(e, "correlation_strain"));
    bind_json_number(add, 7, member(e, "converged"));
    add.bind(8, static_cast<std::int64_t>(derived));
    add.run();
  };
  for (const auto& [k, v] : summary.items())
    if (v.is_object() && v.contains("mean")) insert(k, v, false);
  // The inertial number, when the run does not report it: I = shear_rate / sqrt(sigma_yy)
  // (the time unit tau_I makes it dimensionless), with first-order error propagation.
  if (!summary.contains("inertial_number") && summary.contains("shear_rate") && summary.contains("sigma_yy")) {
    const nlohmann::json& g = summary["shear_rate"];
    const nlohmann::json& p = summary["sigma_yy"];
    if (g["mean"].is_number() && p["mean"].is_number() && p["mean"].get<double>() > 0) {
      const double gm = g["mean"].get<double>(), pm = p["mean"].get<double>();
      const double ge = g.value("stderr", 0.0), pe = p.value("stderr", 0.0);
      const double I = gm / std::sqrt(pm);
      const double rel = std::hypot(gm != 0 ? ge / gm : 0.0, 0.5 * pe / pm);
      nlohmann::json e = {{"mean", I}, {"stderr", std::fabs(I) * rel}};
      if (p.contains("effective_samples")) e["effective_samples"] = p["effective_samples"];
      if (p.contains("correlation_strain")) e["correlation_strain"] = p["correlation_strain"];
      e["converged"] = p.value("converged", false) && g.value("converged", false);
      insert("inertial_number", e, true);
    }
  }

  Statement sum = db_.prepare(
      "INSERT OR REPLACE INTO job_summaries(job_id, outcome, n_particles, steps, samples, strain, wall_seconds, "
      "cpu_seconds, prepare_wall_seconds, steps_per_second, neighbor_builds, threads, resumes, measured_strain, "
      "code_version, summary) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  sum.bind(1, job.id);
  int col = 2;
  for (const char* k : {"outcome", "n_particles", "steps", "samples", "strain", "wall_seconds", "cpu_seconds",
                        "prepare_wall_seconds", "steps_per_second", "neighbor_builds", "threads", "resumes",
                        "measured_strain", "code_version"}) {
    const nlohmann::json* v = member(summary, k);
    if (v && v->is_string()) sum.bind(col++, v->get<std::string>());
    else bind_json_number(sum, col++, v);
  }
  sum.bind(col, summary.dump());
  sum.run();

  db_.prepare("DELETE FROM timeseries WHERE job_id = ?").bind(1, job.id).run();
  if (timeseries_mode != "none" && !timeseries.columns.empty()) {
    std::vector<std::string> names;
    for (const std::string& h : timeseries.columns) names.push_back(timeseries_column_name(h));
    ensure_timeseries_columns(names);
    std::string sql = "INSERT INTO timeseries(job_id, row";
    for (const std::string& n : names) sql += ", " + quote_identifier(n);
    sql += ") VALUES (?, ?";
    for (std::size_t k = 0; k < names.size(); ++k) sql += ", ?";
    sql += ")";
    Statement row = db_.prepare(sql);
    const auto measured = std::find(timeseries.columns.begin(), timeseries.columns.end(), "measured");
    const std::ptrdiff_t measured_col = measured == timeseries.columns.end() ? -1 : measured - timeseries.columns.begin();
    for (std::size_t r = 0; r < timeseries.rows.size(); ++r) {
      const auto& cells = timeseries.rows[r];
      if (timeseries_mode == "measured" && measured_col >= 0 && cells[measured_col] != "1") continue;
      row.bind(1, job.id).bind(2, static_cast<std::int64_t>(r));
      for (std::size_t k = 0; k < cells.size(); ++k) bind_cell(row, static_cast<int>(k + 3), cells[k]);
      row.run();
    }
  }

  store_profiles(job.id, timeseries_mode);

  Statement upd = db_.prepare(
      "UPDATE jobs SET state = 'done', attempts = attempts + 1, ended_at = ?5, code_version = ?6, error = NULL, "
      "owner_host = NULL, owner_pid = NULL, owner_start = NULL, child_pid = NULL" +
      std::string(kHeldBy));
  upd.bind(1, job.id).bind(2, owner.host).bind(3, owner.pid).bind(4, owner.start).bind(5, now);
  if (const nlohmann::json* v = member(summary, "code_version"); v && v->is_string()) upd.bind(6, v->get<std::string>());
  else upd.bind_null(6);
  upd.run();
  end_run(db_, job, "done", 0, "", now);
  tx.commit();
  return true;
}

void Store::store_profiles(const std::string& id, const std::string& mode) {
  db_.prepare("DELETE FROM profiles WHERE job_id = ?").bind(1, id).run();
  if (mode == "none") return;
  static const std::vector<std::string> known(std::begin(kProfileColumns), std::end(kProfileColumns));
  for (const char* axis : {"y", "z"}) {
    const Timeseries t = read_timeseries(job_dir(id) + "/profiles_" + axis + ".csv");
    if (t.columns.empty()) continue;
    std::vector<std::ptrdiff_t> source;  // per known column: its index in the file, or -1
    for (const std::string& k : known) {
      const auto it = std::find(t.columns.begin(), t.columns.end(), k);
      source.push_back(it == t.columns.end() ? -1 : it - t.columns.begin());
    }
    std::string sql = "INSERT INTO profiles(job_id, axis, row";
    for (const std::string& k : known) sql += ", " + k;
    sql += ") VALUES (?, ?, ?";
    for (std::size_t k = 0; k < known.size(); ++k) sql += ", ?";
    sql += ")";
    Statement row = db_.prepare(sql);
    const std::ptrdiff_t measured = source[2];
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const auto& cells = t.rows[r];
      if (mode == "measured" && measured >= 0 && cells[measured] != "1") continue;
      row.bind(1, id).bind(2, axis).bind(3, static_cast<std::int64_t>(r));
      for (std::size_t k = 0; k < known.size(); ++k) {
        if (source[k] < 0) row.bind_null(static_cast<int>(k + 4));
        else bind_cell(row, static_cast<int>(k + 4), cells[source[k]]);
      }
      row.run();
    }
  }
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

bool Store::finish_interrupted(const ClaimedJob& job, const ProcessIdentity& owner, std::optional<int> exit_code,
                               const std::string& note) {
  const double now = unix_time();
  Transaction tx(db_);
  Statement upd = db_.prepare(
      "UPDATE jobs SET state = 'pending', owner_host = NULL, owner_pid = NULL, owner_start = NULL, child_pid = NULL" +
      std::string(kHeldBy));
  upd.bind(1, job.id).bind(2, owner.host).bind(3, owner.pid).bind(4, owner.start).run();
  if (db_.changes() != 1) return false;
  end_run(db_, job, "interrupted", exit_code, note, now);
  tx.commit();
  return true;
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
                    std::optional<int> exit_code) {
  const double now = unix_time();
  Transaction tx(db_);
  Statement upd = db_.prepare(
      "UPDATE jobs SET state = 'pending', owner_host = NULL, owner_pid = NULL, owner_start = NULL, child_pid = NULL" +
      std::string(kHeldBy));
  upd.bind(1, job.id).bind(2, owner.host).bind(3, owner.pid).bind(4, owner.start).run();
  if (db_.changes() == 1) end_run(db_, job, outcome, exit_code, "", now);
  tx.commit();
}

StateCounts Store::counts(const std::optional<std::string>& campaign) {
  StateCounts c;
  for (const char* s : {job_state::pending, job_state::running, job_state::done, job_state::failed}) c.by_state[s] = 0;
  // A campaign that has every job of the store (one store per campaign, the default) is
  // counted on the state index alone; otherwise through its job list.
  bool whole_store = !campaign.has_value();
  if (campaign) {
    Statement n = db_.prepare("SELECT count(*) FROM campaign_jobs WHERE campaign = ?");
    n.bind(1, *campaign);
    n.step();
    whole_store = n.integer(0) == db_.scalar_integer("SELECT count(*) FROM jobs");
  }
  Statement st = whole_store ? db_.prepare("SELECT state, count(*) FROM jobs GROUP BY state")
                             : db_.prepare("SELECT j.state, count(*) FROM campaign_jobs c "
                                           "JOIN jobs j INDEXED BY jobs_state_by_id ON j.job_id = c.job_id "
                                           "WHERE c.campaign = ? GROUP BY j.state");
  if (!whole_store) st.bind(1, *campaign);
  while (st.step()) {
    c.by_state[st.text(0)] = st.integer(1);
    c.total += st.integer(1);
  }
  return c;
}

std::vector<JobRow> Store::failures(const std::optional<std::string>& campaign, std::size_t limit) {
  std::vector<JobRow> out;
  const std::string sql =
      std::string("SELECT ") + kJobColumns + " FROM jobs j JOIN state_points sp ON sp.state_point_id = j.state_point_id " +
      (campaign ? "JOIN campaign_jobs c ON c.job_id = j.job_id AND c.campaign = ?2 " : "") +
      "WHERE j.state = 'failed' ORDER BY j.ended_at DESC LIMIT ?1";
  Statement st = db_.prepare(sql);
  st.bind(1, static_cast<std::int64_t>(limit));
  if (campaign) st.bind(2, *campaign);
  while (st.step()) out.push_back(read_job_row(st));
  return out;
}

}  // namespace grains::campaign
