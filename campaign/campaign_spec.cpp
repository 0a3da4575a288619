#include "campaign/campaign_spec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <set>

#include "campaign/job_identity.hpp"
#include "core/error.hpp"
#include "scene/scene.hpp"
#include "scene/schema_validator.hpp"

namespace grains::campaign {

namespace {

bool is_index(const std::string& s) {
  return !s.empty() && s.size() < 10 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = path.find('.', start);
    out.push_back(path.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return out;
}

[[noreturn]] void fail(const std::string& field, const std::string& what) {
  throw InputError("invalid campaign:\n  " + field + ": " + what);
}

// Generated values are rounded to 12 significant digits, so a range point reads (and hashes)
// like the same number typed by hand: 1e-3, not 0.0009999999999999998.
double round_generated(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.12g", x);
  return std::strtod(buf, nullptr);
}

std::vector<nlohmann::json> range_values(const nlohmann::json& r, bool logarithmic, const std::string& field) {
  const double a = r["start"].get<double>(), b = r["stop"].get<double>();
  const long n = r["count"].get<long>();
  if (n > 1 && a == b) fail(field, "start and stop are both " + r["start"].dump() + " with count " + std::to_string(n) +
                                       "; allowed: start != stop when count > 1 (or use values)");
  std::vector<nlohmann::json> out;
  for (long k = 0; k < n; ++k) {
    double v;
    if (k == 0) v = a;
    else if (k == n - 1) v = b;
    else if (logarithmic) v = std::exp(std::log(a) + (std::log(b) - std::log(a)) * static_cast<double>(k) / (n - 1));
    else v = a + (b - a) * static_cast<double>(k) / (n - 1);
    out.emplace_back(round_generated(v));
  }
  return out;
}

Axis parse_axis(const nlohmann::json& j, const std::string& field) {
  Axis axis;
  axis.field = field;
  if (!j.contains("path")) fail(field + ".path", "missing (required); allowed: a dotted scene path such as protocol.shear_rate");
  axis.path = j["path"].get<std::string>();
  axis.name = j.contains("name") ? j["name"].get<std::string>() : split_path(axis.path).back();
  if (axis.path == "particles.seed")
    fail(field + ".path", "particles.seed is set by campaign.seeds; allowed: any other scene field");
  for (const char* f : kResourceFields)
    if (axis.path == f)
      fail(field + ".path", axis.path + " says how a job runs, not what it computes (see campaign.resources); allowed: any other scene field");
  std::vector<std::string> given;
  for (const char* k : {"values", "range", "log_range"})
    if (j.contains(k)) given.push_back(k);
  if (given.size() != 1)
    fail(field, given.empty() ? "has no values; allowed: exactly one of values, range, log_range"
                              : "has both " + given[0] + " and " + given[1] + "; allowed: exactly one of values, range, log_range");
  if (given[0] == "values") {
    for (const auto& v : j["values"]) axis.values.push_back(v);
  } else {
    axis.values = range_values(j[given[0]], given[0] == "log_range", field + "." + given[0]);
  }
  return axis;
}

}  // namespace

std::string CampaignSpec::database_path() const {
  return store_path.empty() ? "results/" + name + ".sqlite" : store_path;
}

std::vector<const Axis*> CampaignSpec::axes() const {
  std::vector<const Axis*> out;
  for (const AxisGroup& g : groups)
    for (const Axis& a : g.axes) out.push_back(&a);
  return out;
}

std::size_t CampaignSpec::state_point_count() const {
  std::size_t n = 1;
  for (const AxisGroup& g : groups) n *= g.size();
  return n;
}

CampaignSpec parse_campaign(const nlohmann::json& input, const std::string& base_dir) {
  static const SchemaValidator validator("campaign.schema.json");
  if (!input.is_object()) throw InputError("invalid campaign: the top level must be a JSON object");
  nlohmann::json doc = input;
  validator.normalize(doc);
  validator.validate(doc, "campaign");

  CampaignSpec spec;
  spec.name = doc["name"].get<std::string>();
  spec.description = doc.value("description", "");

  const nlohmann::json& base = doc["base_scene"];
  if (base.is_string()) {
    const std::filesystem::path p = std::filesystem::path(base_dir) / base.get<std::string>();
    try {
      spec.base_scene = read_json_file(p.string(), "scene file");
    } catch (const InputError& e) {
      fail("campaign.base_scene", e.what());
    }
  } else if (base.is_object()) {
    spec.base_scene = base;
  } else {
    fail("campaign.base_scene", "got " + base.dump() + "; allowed: a scene object or the path of a scene file");
  }
  if (!spec.base_scene.is_object())
    fail("campaign.base_scene", "is not a JSON object; allowed: a scene (schemas/scene.schema.json)");
  doc["base_scene"] = spec.base_scene;

  const nlohmann::json& seeds = doc["seeds"];
  const bool integral = seeds.is_number_integer() || seeds.is_number_unsigned() ||
                        (seeds.is_number_float() && seeds.get<double>() == std::floor(seeds.get<double>()));
  if (seeds.is_number() && integral) {
    const long n = static_cast<long>(seeds.get<double>());
    for (long k = 1; k <= n; ++k) spec.seeds.push_back(static_cast<std::uint64_t>(k));
  } else if (seeds.is_array()) {
    for (const auto& s : seeds) spec.seeds.push_back(s.get<std::uint64_t>());
  } else {
    fail("campaign.seeds", "got " + seeds.dump() + "; allowed: a count (integer, 1 <= value <= 1000000) or a list of distinct integer seeds");
  }

  std::set<std::string> paths, names;
  const auto& axes = doc["axes"];
  for (std::size_t k = 0; k < axes.size(); ++k) {
    const nlohmann::json& a = axes[k];
    const std::string field = "campaign.axes[" + std::to_string(k) + "]";
    AxisGroup group;
    group.field = field;
    if (a.contains("zip")) {
      for (const char* other : {"path", "name", "values", "range", "log_range"})
        if (a.contains(other)) fail(field, std::string("a zip group has only \"zip\" but this one also has \"") + other + "\"; allowed: either an axis or a zip group");
      for (std::size_t i = 0; i < a["zip"].size(); ++i)
        group.axes.push_back(parse_axis(a["zip"][i], field + ".zip[" + std::to_string(i) + "]"));
      for (const Axis& x : group.axes)
        if (x.values.size() != group.axes.front().values.size())
          fail(x.field, "has " + std::to_string(x.values.size()) + " values but " + group.axes.front().field + " has " +
                            std::to_string(group.axes.front().values.size()) + "; allowed: the same number of values in every zipped axis");
    } else {
      group.axes.push_back(parse_axis(a, field));
    }
    for (const Axis& x : group.axes) {
      if (!paths.insert(x.path).second) fail(x.field + ".path", x.path + " is already an axis; allowed: each scene field on one axis");
      if (!names.insert(x.name).second)
        fail(x.field + (a.contains("zip") || x.name != split_path(x.path).back() ? ".name" : ".path"),
             "the column name " + x.name + " is already used by another axis; allowed: unique names (set \"name\")");
    }
    spec.groups.push_back(std::move(group));
  }

  if (doc.contains("run")) {
    spec.run = doc["run"];
    for (const auto& [k, v] : spec.run.items())
      if (paths.count("run." + k)) fail("campaign.run." + k, "run." + k + " is also an axis; allowed: set it in one place");
  }
  if (doc.contains("resources")) {
    const auto& r = doc["resources"];
    spec.resources.threads_per_job = r.value("threads_per_job", 1);
    spec.resources.concurrent_jobs = r.value("concurrent_jobs", 0);
    spec.resources.max_attempts = r.value("max_attempts", 3);
    spec.resources.checkpoint_minutes = r.value("checkpoint_minutes", 5.0);
  }
  if (doc.contains("store")) {
    spec.store_path = doc["store"].value("path", "");
    spec.timeseries = doc["store"].value("timeseries", "measured");
  }
  spec.document = doc;
  return spec;
}

CampaignSpec load_campaign_file(const std::string& path) {
  const nlohmann::json doc = read_json_file(path, "campaign file");
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  return parse_campaign(doc, dir.empty() ? "." : dir.string());
}

const nlohmann::json* find_path(const nlohmann::json& doc, const std::string& path) {
  const nlohmann::json* cur = &doc;
  for (const std::string& seg : split_path(path)) {
    if (cur->is_object()) {
      const auto it = cur->find(seg);
      if (it == cur->end()) return nullptr;
      cur = &*it;
    } else if (cur->is_array() && is_index(seg) && std::stoul(seg) < cur->size()) {
      cur = &(*cur)[std::stoul(seg)];
    } else {
      return nullptr;
    }
  }
  return cur;
}

void set_path(nlohmann::json& doc, const std::string& path, const nlohmann::json& value, const std::string& field) {
  const std::vector<std::string> segs = split_path(path);
  nlohmann::json* cur = &doc;
  std::string walked;
  for (std::size_t k = 0; k < segs.size(); ++k) {
    const std::string& seg = segs[k];
    const bool last = k + 1 == segs.size();
    nlohmann::json* next = nullptr;
    if (cur->is_object()) {
      if (!last && !cur->contains(seg)) (*cur)[seg] = nlohmann::json::object();
      next = &(*cur)[seg];
    } else if (cur->is_array() && is_index(seg)) {
      const std::size_t i = std::stoul(seg);
      if (i >= cur->size())
        fail(field, path + ": index " + seg + " is beyond the " + std::to_string(cur->size()) + " items of " + walked +
                        "; allowed: 0.." + std::to_string(cur->size() == 0 ? 0 : cur->size() - 1));
      next = &(*cur)[i];
    } else {
      fail(field, path + " goes through " + (walked.empty() ? "the scene" : walked) + ", which is " +
                      std::string(cur->type_name()) + ", not an object; allowed: a path of object keys (and array indices)");
    }
    walked += (walked.empty() ? "" : ".") + seg;
    if (last) *next = value;
    cur = next;
  }
}

void normalize_scene(nlohmann::json& scene) {
  static const SchemaValidator scene_validator("scene.schema.json");
  // Twice: the first pass fills defaults as the schema writes them ("default": 10 at a number
  // field stays an integer), the second converts those to their type as well, so an omitted
  // default and an explicit one are the same scene.
  scene_validator.normalize(scene);
  scene_validator.normalize(scene);
  // The engine's own defaults (controller gains, the chosen time step), so that a job's
  // identity says which dt it runs at even when the campaign file gives none.
  complete_scene_defaults(scene);
}

nlohmann::json runnable_scene(const nlohmann::json& identity, int threads) {
  nlohmann::json s = identity;
  s["threads"] = threads;
  // The run's progress file (the campaign's ETA) is rewritten at this interval.
  if (s.contains("run") && s["run"].is_object()) s["run"]["progress_every_seconds"] = 2.0;
  // Every default explicit and typed, so the scene grains run writes back (and resumes from)
  // is this one exactly.
  normalize_scene(s);
  return s;
}

namespace {

std::string value_text(const nlohmann::json& v) { return v.dump(); }

// A grid point that load_scene rejects: name the axis (or campaign.run key) whose field the
// scene error is about, else the base scene.
[[noreturn]] void bad_point(const CampaignSpec& spec, const std::vector<std::pair<const Axis*, std::size_t>>& point,
                            const std::string& message) {
  std::string detail = message;
  const std::string head = "invalid scene:";
  if (detail.rfind(head, 0) == 0) detail = detail.substr(head.size());
  if (!detail.empty() && detail[0] == '\n') detail = detail.substr(1);
  std::string where;
  for (const auto& [axis, idx] : point)
    if (message.find("scene." + axis->path) != std::string::npos) {
      where = axis->field + ".values[" + std::to_string(idx) + "] (" + axis->path + " = " + value_text(axis->values[idx]) + ")";
      break;
    }
  if (where.empty())
    for (const auto& [k, v] : spec.run.items())
      if (message.find("scene.run." + k) != std::string::npos) {
        where = "campaign.run." + k + " (" + value_text(v) + ")";
        break;
      }
  if (where.empty()) {
    where = "campaign.base_scene";
    if (!point.empty()) {
      where += " at the grid point";
      for (std::size_t k = 0; k < point.size(); ++k)
        where += (k ? ", " : " ") + point[k].first->path + " = " + value_text(point[k].first->values[point[k].second]);
    }
  }
  throw InputError("invalid campaign: " + where + " gives an invalid scene:\n" + detail);
}

}  // namespace

void for_each_job(const CampaignSpec& spec, const std::function<void(Job&&)>& visit) {
  const std::size_t n_points = spec.state_point_count();
  // Pass 1, once per state point: its scene as the engine completes it (schema and physics
  // checked with load_scene; the seed cannot make it invalid, nor change any default), its
  // grid parameters and id. Pass 2 makes the jobs in run order (seed-major) from these alone,
  // so a campaign of 10^5 jobs never holds 10^5 scenes.
  struct Point {
    nlohmann::json completed;
    nlohmann::json parameters;
    std::string id;
  };
  std::vector<Point> points;
  points.reserve(n_points);
  std::map<std::string, std::size_t> seen;  // job id of the first seed -> grid point
  std::vector<std::vector<std::size_t>> counters;  // axis value indices of each grid point

  std::vector<std::size_t> counter(spec.groups.size(), 0);  // mixed radix, last group fastest
  for (std::size_t p = 0; p < n_points && !spec.seeds.empty(); ++p) {
    nlohmann::json scene = spec.base_scene;
    std::vector<std::pair<const Axis*, std::size_t>> point;
    for (std::size_t g = 0; g < spec.groups.size(); ++g)
      for (const Axis& axis : spec.groups[g].axes) {
        const nlohmann::json& v = axis.values[counter[g]];
        set_path(scene, axis.path, v, axis.field + ".path");
        point.emplace_back(&axis, counter[g]);
      }
    if (!spec.run.empty()) {
      if (!scene.contains("run") || !scene["run"].is_object()) scene["run"] = nlohmann::json::object();
      for (const auto& [k, v] : spec.run.items()) scene["run"][k] = v;
    }
    if (!scene.contains("particles") || !scene["particles"].is_object()) scene["particles"] = nlohmann::json::object();
    scene["particles"]["seed"] = spec.seeds.front();
    Point pt;
    try {
      pt.completed = load_scene(scene).json;
    } catch (const InputError& e) {
      bad_point(spec, point, e.what());
    }
    pt.completed["particles"]["seed"] = spec.seeds.front();
    const nlohmann::json first = identity_scene(pt.completed);
    const std::string first_id = job_id(pt.completed);
    pt.id = state_point_id(pt.completed);
    pt.parameters = nlohmann::json::object();
    for (const auto& [axis, idx] : point) {
      const nlohmann::json* v = find_path(first, axis->path);
      pt.parameters[axis->path] = v ? *v : axis->values[idx];
    }
    const auto [it, inserted] = seen.emplace(first_id, p);
    if (!inserted) {
      // Name the axis whose two values differ as written but not as scene values (1 and 1.0).
      const std::vector<std::size_t>& other = counters[it->second];
      std::string where = "campaign.axes", values;
      for (std::size_t g = 0; g < spec.groups.size(); ++g)
        if (other[g] != counter[g]) {
          const Axis& axis = spec.groups[g].axes.front();
          where = axis.field + ".values";
          values = " (" + value_text(axis.values[other[g]]) + " and " + value_text(axis.values[counter[g]]) + ")";
          break;
        }
      throw InputError("invalid campaign:\n  " + where + ": two grid points" + values + " are the same scene (job " +
                       first_id + "; numbers are compared after conversion to their schema type); allowed: distinct values");
    }
    counters.push_back(counter);
    points.push_back(std::move(pt));
    for (std::size_t g = spec.groups.size(); g-- > 0;) {
      if (++counter[g] < spec.groups[g].size()) break;
      counter[g] = 0;
    }
  }
  for (std::size_t si = 0; si < spec.seeds.size(); ++si)
    for (std::size_t p = 0; p < points.size(); ++p) {
      nlohmann::json s = points[p].completed;
      s["particles"]["seed"] = spec.seeds[si];
      Job job;
      job.scene = identity_scene(s);
      job.id = job_id(s);
      job.state_point_id = points[p].id;
      job.seed = spec.seeds[si];
      job.position = static_cast<long>(si * n_points + p);
      job.parameters = points[p].parameters;
      visit(std::move(job));
    }
}

std::vector<Job> expand(const CampaignSpec& spec) {
  std::vector<Job> jobs;
  jobs.reserve(spec.job_count());
  for_each_job(spec, [&](Job&& j) { jobs.push_back(std::move(j)); });
  return jobs;
}

}  // namespace grains::campaign
