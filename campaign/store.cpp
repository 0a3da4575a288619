// The store: opening (and migrating) the database, registering campaigns and their jobs, and
// the questions the scheduler and `campaign status` ask. Claims and runs: store_claims.cpp;
// ingesting a finished run: store_results.cpp.
#include "campaign/store.hpp"

#include <cctype>
#include <filesystem>
#include <set>

#include "campaign/job_identity.hpp"
#include "campaign/store_schema.hpp"
#include "version.hpp"

namespace grains::campaign {

namespace {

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
