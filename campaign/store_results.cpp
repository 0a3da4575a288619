// Ingesting a finished run into the store: its steady-state results and summary, its time
// series (columns added as runs bring new ones) and its profiles.
#include <algorithm>
#include <cctype>
#include <cmath>

#include "campaign/store.hpp"
#include "campaign/store_detail.hpp"
#include "observables/profiles.hpp"

namespace grains::campaign {

using store_detail::end_run;
using store_detail::kHeldBy;
using store_detail::still_held;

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

std::vector<Store::StoredSummary> Store::done_summaries(const std::optional<std::string>& campaign) {
  std::string sql =
      "SELECT j.job_id, j.seed, s.summary FROM jobs j JOIN job_summaries s ON s.job_id = j.job_id WHERE j.state = 'done'";
  if (campaign) sql += " AND j.job_id IN (SELECT job_id FROM campaign_jobs WHERE campaign = ?)";
  sql += " ORDER BY j.job_id";
  Statement st = db_.prepare(sql);
  if (campaign) st.bind(1, *campaign);
  std::vector<StoredSummary> out;
  while (st.step())
    out.push_back({st.text(0), static_cast<std::uint64_t>(st.integer(1)), nlohmann::json::parse(st.text(2))});
  return out;
}

void Store::replace_summary(const std::string& job_id, const nlohmann::json& summary) {
  Statement st = db_.prepare("UPDATE job_summaries SET summary = ? WHERE job_id = ? "
                             "AND job_id IN (SELECT job_id FROM jobs WHERE state = 'done')");
  st.bind(1, summary.dump()).bind(2, job_id).run();
  if (st.changes() != 1) throw std::runtime_error("job " + job_id + " has no stored summary of a done run in " + path_);
}

}  // namespace grains::campaign
