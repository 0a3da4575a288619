#include "campaign/query.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "campaign/text_table.hpp"
#include "core/error.hpp"

namespace grains::campaign {

namespace {

enum class Source { Parameter, Seed, JobColumn, SummaryColumn, Quantity, QuantityField, Count };

struct Ref {
  Source source = Source::Parameter;
  std::string key;    // scene path, column or quantity
  std::string field;  // QuantityField: mean, stderr, ...
  bool operator==(const Ref& o) const { return source == o.source && key == o.key && field == o.field; }
  // With --ensemble: filters on these apply to the averages, all others to the jobs averaged.
  bool is_average() const {
    return source == Source::Quantity || source == Source::Count ||
           (source == Source::QuantityField && (field == "mean" || field == "stderr"));
  }
};

const std::vector<std::string> kJobColumns = {"job_id", "state", "attempts", "host", "code_version", "error",
                                              "started_at", "ended_at", "state_point_id"};
const std::vector<std::string> kSummaryColumns = {"outcome", "wall_seconds", "cpu_seconds", "prepare_wall_seconds",
                                                  "steps", "samples", "strain", "measured_strain", "n_particles",
                                                  "steps_per_second", "neighbor_builds", "threads", "resumes"};
const std::vector<std::string> kQuantityFields = {"mean", "stderr", "effective_samples", "correlation_strain",
                                                  "converged", "derived"};
// The quantities of summary.json today; the store's own list is added at run time.
const std::vector<std::string> kKnownQuantities = {
    "sigma_xy", "sigma_yy", "sigma_xx", "sigma_zz", "pressure", "kinetic_sigma_xy", "kinetic_sigma_yy",
    "total_sigma_xy", "total_sigma_yy", "phi", "z", "z_without_rattlers", "rattler_fraction", "kinetic_energy",
    "rotational_energy", "shear_rate", "mu", "total_mu", "inertial_number", "ly"};
// Short names of the dimensionless numbers: I (dry), J and St (wet runs).
const std::map<std::string, std::string> kAliases = {
    {"I", "inertial_number"}, {"J", "viscous_number"}, {"St", "stokes_number"}};

bool contains(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

std::string trim(const std::string& s) {
  const std::size_t a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  const std::size_t b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  std::stringstream ss(path);
  std::string seg;
  while (std::getline(ss, seg, '.')) out.push_back(seg);
  return out;
}

// "particles.radii.1" -> "$.particles.radii[1]"
std::string json_path(const std::string& path) {
  std::string out = "$";
  for (const std::string& seg : split_path(path)) {
    if (!seg.empty() && std::all_of(seg.begin(), seg.end(), ::isdigit)) out += "[" + seg + "]";
    else out += ".\"" + seg + "\"";
  }
  return out;
}

struct Context {
  std::map<std::string, std::string> axis_paths;  // column name -> scene path
  std::vector<std::string> axis_names;            // in axis order
  std::set<std::string> ambiguous;                // names of different paths in different campaigns
  std::set<std::string> quantities;
};

Context load_context(Store& store, const std::optional<std::string>& campaign) {
  Context ctx;
  std::vector<std::string> names = campaign ? std::vector<std::string>{*campaign} : store.campaign_names();
  for (const std::string& name : names) {
    const std::optional<nlohmann::json> spec = store.campaign_spec(name);
    if (!spec) throw InputError("no campaign '" + name + "' in " + store.path() + "; it has: " + join(store.campaign_names(), ", "));
    auto add = [&](const nlohmann::json& axis) {
      const std::string path = axis.value("path", "");
      if (path.empty()) return;
      const std::string n = axis.contains("name") ? axis["name"].get<std::string>() : split_path(path).back();
      const auto it = ctx.axis_paths.find(n);
      if (it == ctx.axis_paths.end()) {
        if (!ctx.ambiguous.count(n)) {
          ctx.axis_paths[n] = path;
          ctx.axis_names.push_back(n);
        }
      } else if (it->second != path) {
        ctx.ambiguous.insert(n);
        ctx.axis_paths.erase(it);
        ctx.axis_names.erase(std::find(ctx.axis_names.begin(), ctx.axis_names.end(), n));
      }
    };
    for (const auto& a : spec->value("axes", nlohmann::json::array())) {
      if (a.contains("zip"))
        for (const auto& z : a["zip"]) add(z);
      else
        add(a);
    }
  }
  ctx.quantities.insert(kKnownQuantities.begin(), kKnownQuantities.end());
  Statement st = store.db().prepare("SELECT DISTINCT quantity FROM results");
  while (st.step()) ctx.quantities.insert(st.text(0));
  return ctx;
}

[[noreturn]] void unknown_name(const std::string& what, const std::string& name, const Context& ctx) {
  std::vector<std::string> q(ctx.quantities.begin(), ctx.quantities.end());
  throw InputError(what + " '" + name + "': unknown name; allowed: parameters (" +
                   join(ctx.axis_names, ", ") + (ctx.axis_names.empty() ? "" : ", ") +
                   "seed, or a scene path such as protocol.phi), results (I, " + join(q, ", ") +
                   "; q.stderr and other fields: " + join(kQuantityFields, ", ") + "), job fields (" + join(kJobColumns, ", ") +
                   ", " + join(kSummaryColumns, ", ") + "), n with --ensemble");
}

bool scene_path_exists(Store& store, const std::string& path) {
  Statement st = store.db().prepare("SELECT 1 FROM state_points WHERE json_type(scene, ?) IS NOT NULL LIMIT 1");
  st.bind(1, json_path(path));
  return st.step();
}

Ref resolve(const std::string& raw, const std::string& what, const Context& ctx, Store& store) {
  const std::string name = trim(raw);
  if (name.empty()) throw InputError(what + ": empty name");
  auto quantity = [&](const std::string& q) -> std::optional<std::string> {
    const auto a = kAliases.find(q);
    const std::string real = a == kAliases.end() ? q : a->second;
    if (ctx.quantities.count(real)) return real;
    return std::nullopt;
  };
  if (name == "n") return {Source::Count, "n", ""};
  if (name == "seed" || name == "particles.seed") return {Source::Seed, "seed", ""};
  if (contains(kJobColumns, name)) return {Source::JobColumn, name, ""};
  if (contains(kSummaryColumns, name)) return {Source::SummaryColumn, name, ""};
  if (const auto it = ctx.axis_paths.find(name); it != ctx.axis_paths.end()) return {Source::Parameter, it->second, ""};
  if (ctx.ambiguous.count(name))
    throw InputError(what + " '" + name + "': the campaigns in this store use it for different scene paths; allowed: the full path (e.g. protocol." + name + ")");
  const std::size_t dot = name.find('.');
  if (dot != std::string::npos) {
    const std::string head = name.substr(0, dot), tail = name.substr(dot + 1);
    if (head == "result") {
      if (const auto q = quantity(tail)) return {Source::Quantity, *q, ""};
      unknown_name(what, name, ctx);
    }
    if (tail.find('.') == std::string::npos && contains(kQuantityFields, tail))
      if (const auto q = quantity(head)) return {Source::QuantityField, *q, tail};
    if (!scene_path_exists(store, name))
      throw InputError(what + " '" + name + "': no job's scene has this field; allowed: a dotted scene path such as protocol.phi or contact.friction, or q.stderr for a result q (fields: " + join(kQuantityFields, ", ") + ")");
    return {Source::Parameter, name, ""};
  }
  if (const auto q = quantity(name)) return {Source::Quantity, *q, ""};
  unknown_name(what, name, ctx);
}

enum class Op { Eq, Ne, Lt, Le, Gt, Ge };

struct Filter {
  std::string text;
  Ref ref;
  Op op = Op::Eq;
  std::string literal;
  std::optional<double> number;
};

std::vector<std::string> split_filters(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  std::size_t k = 0;
  auto flush = [&] {
    if (!trim(cur).empty()) out.push_back(trim(cur));
    cur.clear();
  };
  while (k < s.size()) {
    if (s[k] == ',') {
      flush();
      ++k;
    } else if (s.compare(k, 2, "&&") == 0) {
      flush();
      k += 2;
    } else if ((s.compare(k, 5, " and ") == 0) || (s.compare(k, 5, " AND ") == 0)) {
      flush();
      k += 5;
    } else {
      cur += s[k++];
    }
  }
  flush();
  return out;
}

Filter parse_filter(const std::string& text, const Context& ctx, Store& store) {
  static const std::vector<std::pair<std::string, Op>> ops = {{"<=", Op::Le}, {">=", Op::Ge}, {"!=", Op::Ne},
                                                               {"==", Op::Eq}, {"=", Op::Eq},  {"<", Op::Lt},
                                                               {">", Op::Gt}};
  std::size_t best = std::string::npos, len = 0;
  Op op = Op::Eq;
  for (const auto& [sym, o] : ops) {
    const std::size_t p = text.find(sym);
    if (p != std::string::npos && (p < best || (p == best && sym.size() > len))) {
      best = p;
      len = sym.size();
      op = o;
    }
  }
  if (best == std::string::npos || best == 0)
    throw InputError("--where '" + text + "': no comparison; allowed: NAME OP VALUE with OP one of = != < <= > >= (e.g. --where 'shear_rate<=1e-2'), several joined by 'and'");
  Filter f;
  f.text = text;
  f.op = op;
  f.ref = resolve(text.substr(0, best), "--where '" + text + "'", ctx, store);
  std::string v = trim(text.substr(best + len));
  if (v.size() >= 2 && (v.front() == '\'' || v.front() == '"') && v.back() == v.front()) v = v.substr(1, v.size() - 2);
  else if (v.empty()) throw InputError("--where '" + text + "': no value after the comparison");
  f.literal = v;
  if (v == "true") f.number = 1;
  else if (v == "false") f.number = 0;
  else {
    char* end = nullptr;
    const double d = std::strtod(v.c_str(), &end);
    if (end && *end == '\0' && !v.empty()) f.number = d;
  }
  // A name that only holds numbers compared with something that is not one is a mistake
  // (a typo, or text meant for another field), not a filter that silently matches nothing.
  const bool numeric = f.ref.source == Source::Quantity || f.ref.source == Source::Seed ||
                       f.ref.source == Source::Count || f.ref.source == Source::QuantityField ||
                       (f.ref.source == Source::SummaryColumn && f.ref.key != "outcome") ||
                       (f.ref.source == Source::JobColumn && (f.ref.key == "attempts" || f.ref.key == "started_at" ||
                                                              f.ref.key == "ended_at"));
  if (numeric && !f.number)
    throw InputError("--where '" + text + "': " + trim(text.substr(0, best)) + " is a number, got '" + v +
                     "'; allowed: a number (or true/false)");
  return f;
}

bool compare_numbers(double a, Op op, double b) {
  const bool eq = std::fabs(a - b) <= 1e-9 * std::max(std::fabs(a), std::fabs(b));
  switch (op) {
    case Op::Eq: return eq;
    case Op::Ne: return !eq;
    case Op::Lt: return a < b && !eq;
    case Op::Le: return a < b || eq;
    case Op::Gt: return a > b && !eq;
    case Op::Ge: return a > b || eq;
  }
  return false;
}

bool matches(const Filter& f, const QueryCell& c) {
  if (c.kind == QueryCell::Kind::Null) return false;
  if (c.is_number() && f.number) return compare_numbers(c.number(), f.op, *f.number);
  std::string s;
  if (c.kind == QueryCell::Kind::Text) s = c.text;
  else if (c.kind == QueryCell::Kind::Integer) s = std::to_string(c.integer);
  else s = exact_number(c.real);
  if (f.ref.source == Source::JobColumn && f.ref.key == "job_id" && (f.op == Op::Eq || f.op == Op::Ne)) {
    const bool prefix = s.rfind(f.literal, 0) == 0;
    return f.op == Op::Eq ? prefix : !prefix;
  }
  const int cmp = s.compare(f.literal);
  switch (f.op) {
    case Op::Eq: return cmp == 0;
    case Op::Ne: return cmp != 0;
    case Op::Lt: return cmp < 0;
    case Op::Le: return cmp <= 0;
    case Op::Gt: return cmp > 0;
    case Op::Ge: return cmp >= 0;
  }
  return false;
}

QueryCell read_cell(Statement& st, int c) {
  QueryCell cell;
  switch (st.type(c)) {
    case SQLITE_INTEGER: cell.kind = QueryCell::Kind::Integer; cell.integer = st.integer(c); break;
    case SQLITE_FLOAT: cell.kind = QueryCell::Kind::Real; cell.real = st.real(c); break;
    case SQLITE_NULL: break;
    default: cell.kind = QueryCell::Kind::Text; cell.text = st.text(c); break;
  }
  return cell;
}

QueryCell real_cell(double v) {
  QueryCell c;
  c.kind = QueryCell::Kind::Real;
  c.real = v;
  return c;
}

// Jobs as fetched: the value of each needed ref.
struct JobRows {
  std::vector<Ref> refs;
  std::vector<std::string> state_points;        // per row
  std::vector<std::string> states;              // per row
  std::vector<std::vector<QueryCell>> values;   // per row, per ref
};

JobRows fetch(Store& store, const std::vector<Ref>& refs, const Context& ctx, const std::optional<std::string>& campaign) {
  JobRows out;
  out.refs = refs;
  std::vector<std::string> select = {"j.state_point_id", "j.state"};
  std::vector<std::string> joins, binds;
  std::map<std::string, std::string> result_alias;  // quantity -> table alias
  bool summaries = false;
  std::vector<std::pair<int, int>> ref_columns;     // first select column of each ref, and how many
  for (const Ref& r : refs) {
    const int first = static_cast<int>(select.size());
    auto alias = [&](const std::string& q) {
      auto it = result_alias.find(q);
      if (it != result_alias.end()) return it->second;
      std::string a = "r";
      a += std::to_string(result_alias.size());
      joins.push_back("LEFT JOIN results " + a + " ON " + a + ".job_id = j.job_id AND " + a + ".quantity = ?");
      binds.push_back(q);
      result_alias[q] = a;
      return a;
    };
    switch (r.source) {
      case Source::Parameter: {
        char* quoted = sqlite3_mprintf("%Q", json_path(r.key).c_str());
        select.push_back(std::string("json_extract(sp.scene, ") + quoted + ")");
        sqlite3_free(quoted);
        break;
      }
      case Source::Seed: select.push_back("j.seed"); break;
      case Source::JobColumn: select.push_back("j." + r.key); break;
      case Source::SummaryColumn: select.push_back("s." + r.key); summaries = true; break;
      case Source::Quantity: {
        const std::string a = alias(r.key);
        select.push_back(a + ".mean");
        select.push_back(a + ".stderr");
        break;
      }
      case Source::QuantityField: select.push_back(alias(r.key) + "." + r.field); break;
      case Source::Count: select.push_back("NULL"); break;
    }
    ref_columns.emplace_back(first, static_cast<int>(select.size()) - first);
  }
  std::string sql = "SELECT " + join(select, ", ") +
                    " FROM jobs j JOIN state_points sp ON sp.state_point_id = j.state_point_id ";
  if (campaign) sql += "JOIN campaign_jobs cj ON cj.job_id = j.job_id AND cj.campaign = ? ";
  if (summaries) sql += "LEFT JOIN job_summaries s ON s.job_id = j.job_id ";
  sql += join(joins, " ");
  std::vector<std::string> order;
  for (const std::string& n : ctx.axis_names) {
    char* quoted = sqlite3_mprintf("%Q", json_path(ctx.axis_paths.at(n)).c_str());
    order.push_back(std::string("json_extract(sp.scene, ") + quoted + ")");
    sqlite3_free(quoted);
  }
  order.push_back("j.seed");
  order.push_back("j.job_id");
  sql += " ORDER BY " + join(order, ", ");

  Statement st = store.db().prepare(sql);
  int b = 1;
  if (campaign) st.bind(b++, *campaign);
  for (const std::string& q : binds) st.bind(b++, q);
  while (st.step()) {
    out.state_points.push_back(st.text(0));
    out.states.push_back(st.text(1));
    std::vector<QueryCell> row;
    for (std::size_t k = 0; k < refs.size(); ++k) {
      const auto [first, count] = ref_columns[k];
      QueryCell c = read_cell(st, first);
      if (count == 2 && !st.is_null(first + 1)) c.error = st.real(first + 1);
      row.push_back(std::move(c));
    }
    out.values.push_back(std::move(row));
  }
  return out;
}

std::size_t index_of(const std::vector<Ref>& refs, const Ref& r) {
  return static_cast<std::size_t>(std::find(refs.begin(), refs.end(), r) - refs.begin());
}

}  // namespace

QueryResult run_query(Store& store, const QueryOptions& options) {
  if (options.format != "table" && options.format != "csv" && options.format != "json")
    throw InputError("--format '" + options.format + "': allowed: table, csv, json");
  const Context ctx = load_context(store, options.campaign);

  // Columns: asked for, or the defaults.
  std::vector<std::string> labels;
  for (const std::string& c : options.columns)
    for (const std::string& part : split_filters(c)) labels.push_back(part);
  std::vector<Ref> columns;
  if (labels.empty()) {
    if (!options.ensemble) labels.push_back("job_id");
    for (const std::string& n : ctx.axis_names) labels.push_back(n);
    labels.push_back(options.ensemble ? "n" : "seed");
    if (!options.ensemble) labels.push_back("state");
    for (const char* q : {"mu", "I", "phi", "sigma_yy", "sigma_xy", "z"})
      if (!ctx.axis_paths.count(q)) labels.push_back(q);
  }
  for (const std::string& l : labels) {
    Ref r = resolve(l, "--columns " + l, ctx, store);
    if (!options.ensemble && r.source == Source::Count)
      throw InputError("--columns n: the number of realisations exists only with --ensemble");
    if (options.ensemble) {
      const bool ok = r.source == Source::Parameter || r.source == Source::Count || r.source == Source::Quantity ||
                      (r.source == Source::QuantityField && (r.field == "mean" || r.field == "stderr")) ||
                      (r.source == Source::JobColumn && r.key == "state_point_id");
      if (!ok)
        throw InputError("--columns " + l + ": a per-job value, not available with --ensemble (it averages over seeds); allowed: parameters, n, results and their .mean or .stderr");
    }
    columns.push_back(r);
  }
  std::vector<Filter> filters;
  for (const std::string& w : options.where)
    for (const std::string& part : split_filters(w)) filters.push_back(parse_filter(part, ctx, store));

  std::vector<Ref> refs;
  auto need = [&](const Ref& r) {
    Ref base = r;
    if (options.ensemble && r.source == Source::QuantityField && (r.field == "mean" || r.field == "stderr"))
      base = {Source::Quantity, r.key, ""};  // the average is over job means
    if (index_of(refs, base) == refs.size()) refs.push_back(base);
  };
  for (const Ref& r : columns) need(r);
  for (const Filter& f : filters) need(f.ref);
  const JobRows jobs = fetch(store, refs, ctx, options.campaign);

  QueryResult result;
  for (std::size_t k = 0; k < columns.size(); ++k)
    result.columns.push_back({trim(labels[k]), columns[k].source == Source::Quantity});

  if (!options.ensemble) {
    for (std::size_t row = 0; row < jobs.values.size(); ++row) {
      const auto& v = jobs.values[row];
      const bool keep = std::all_of(filters.begin(), filters.end(),
                                    [&](const Filter& f) { return matches(f, v[index_of(refs, f.ref)]); });
      if (!keep) continue;
      std::vector<QueryCell> out;
      for (const Ref& c : columns) out.push_back(v[index_of(refs, c)]);
      result.rows.push_back(std::move(out));
    }
    return result;
  }

  // Ensemble: the jobs (after the per-job filters) grouped by state point, in their order.
  std::vector<std::string> order;
  std::map<std::string, std::vector<std::size_t>> groups;
  for (std::size_t row = 0; row < jobs.values.size(); ++row) {
    const auto& v = jobs.values[row];
    const bool keep = std::all_of(filters.begin(), filters.end(), [&](const Filter& f) {
      return f.ref.is_average() || matches(f, v[index_of(refs, f.ref)]);
    });
    if (!keep) continue;
    auto& g = groups[jobs.state_points[row]];
    if (g.empty()) order.push_back(jobs.state_points[row]);
    g.push_back(row);
  }
  auto aggregate = [&](const std::vector<std::size_t>& rows, const Ref& r) -> QueryCell {
    if (r.source == Source::Count) {
      QueryCell c;
      c.kind = QueryCell::Kind::Integer;
      c.integer = std::count_if(rows.begin(), rows.end(), [&](std::size_t k) { return jobs.states[k] == job_state::done; });
      return c;
    }
    if (r.source != Source::Quantity && r.source != Source::QuantityField) return jobs.values[rows.front()][index_of(refs, r)];
    const std::size_t idx = index_of(refs, Ref{Source::Quantity, r.key, ""});
    std::vector<std::pair<double, double>> x;
    for (std::size_t k : rows)
      if (jobs.values[k][idx].is_number()) x.emplace_back(jobs.values[k][idx].number(), jobs.values[k][idx].error.value_or(NAN));
    if (x.empty()) return {};
    const EnsembleStat e = ensemble_stat(x, options.error_rule);
    if (r.source == Source::QuantityField && r.field == "stderr") return e.stderr_ ? real_cell(*e.stderr_) : QueryCell{};
    QueryCell c = real_cell(e.mean);
    if (r.source == Source::Quantity) c.error = e.stderr_;
    return c;
  };
  for (const std::string& sp : order) {
    const auto& rows = groups[sp];
    const bool keep = std::all_of(filters.begin(), filters.end(), [&](const Filter& f) {
      return !f.ref.is_average() || matches(f, aggregate(rows, f.ref));
    });
    if (!keep) continue;
    std::vector<QueryCell> out;
    for (const Ref& c : columns) out.push_back(aggregate(rows, c));
    result.rows.push_back(std::move(out));
  }
  return result;
}

std::string format_query(const QueryResult& result, const std::string& format) {
  auto plain = [](const QueryCell& c, bool exact) -> std::string {
    switch (c.kind) {
      case QueryCell::Kind::Null: return "";
      case QueryCell::Kind::Integer: return std::to_string(c.integer);
      case QueryCell::Kind::Real: return exact ? exact_number(c.real) : short_number(c.real);
      case QueryCell::Kind::Text: return c.text;
    }
    return "";
  };
  if (format == "csv") {
    std::vector<std::string> header;
    for (const QueryColumn& c : result.columns) {
      header.push_back(csv_field(c.label));
      if (c.has_error) header.push_back(csv_field(c.label + "_stderr"));
    }
    std::string out = join(header, ",") + "\n";
    for (const auto& row : result.rows) {
      std::vector<std::string> cells;
      for (std::size_t k = 0; k < row.size(); ++k) {
        cells.push_back(csv_field(plain(row[k], true)));
        if (result.columns[k].has_error) cells.push_back(row[k].error ? exact_number(*row[k].error) : "");
      }
      out += join(cells, ",") + "\n";
    }
    return out;
  }
  if (format == "json") {
    nlohmann::json rows = nlohmann::json::array();
    auto value = [](const QueryCell& c) -> nlohmann::json {
      switch (c.kind) {
        case QueryCell::Kind::Null: return nullptr;
        case QueryCell::Kind::Integer: return c.integer;
        case QueryCell::Kind::Real: return std::isfinite(c.real) ? nlohmann::json(c.real) : nlohmann::json(nullptr);
        case QueryCell::Kind::Text: {
          // Scene values that are JSON (arrays, objects) stay JSON.
          if (!c.text.empty() && (c.text[0] == '[' || c.text[0] == '{')) {
            nlohmann::json j = nlohmann::json::parse(c.text, nullptr, false);
            if (!j.is_discarded()) return j;
          }
          return c.text;
        }
      }
      return nullptr;
    };
    for (const auto& row : result.rows) {
      nlohmann::json o = nlohmann::json::object();
      for (std::size_t k = 0; k < row.size(); ++k) {
        o[result.columns[k].label] = value(row[k]);
        if (result.columns[k].has_error)
          o[result.columns[k].label + "_stderr"] = row[k].error ? nlohmann::json(*row[k].error) : nlohmann::json(nullptr);
      }
      rows.push_back(std::move(o));
    }
    return rows.dump(2) + "\n";
  }
  TextTable t;
  for (const QueryColumn& c : result.columns) t.header.push_back(c.label);
  t.right_align.assign(result.columns.size(), false);
  for (const auto& row : result.rows) {
    std::vector<std::string> cells;
    for (std::size_t k = 0; k < row.size(); ++k) {
      const QueryCell& c = row[k];
      if (c.is_number()) t.right_align[k] = true;
      if (result.columns[k].has_error && c.is_number()) cells.push_back(with_error(c.number(), c.error));
      else if (result.columns[k].label == "job_id" && c.kind == QueryCell::Kind::Text) cells.push_back(c.text.substr(0, 12));
      else cells.push_back(plain(c, false));
    }
    t.rows.push_back(std::move(cells));
  }
  std::string out = t.render();
  if (result.rows.empty()) out += "(no rows)\n";
  return out;
}

}  // namespace grains::campaign
