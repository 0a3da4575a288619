#include "analysis/dataset.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <iomanip>
#include <sstream>

#include "campaign/ensemble.hpp"
#include "campaign/job_parameters.hpp"
#include "campaign/job_identity.hpp"
#include "core/error.hpp"

namespace grains::analysis {

using campaign::Statement;
using campaign::Store;

namespace {

bool is_sqlite_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char header[16] = {};
  in.read(header, sizeof header);
  return in.gcount() == 16 && std::string(header, 15) == "SQLite format 3";
}

std::string campaign_filter(const Selection& s, const char* job_column) {
  return s.campaign ? std::string(" AND ") + job_column + " IN (SELECT job_id FROM campaign_jobs WHERE campaign = ?1)" : "";
}

void check_campaign(Store& store, const Selection& s) {
  if (!s.campaign) return;
  const std::vector<std::string> names = store.campaign_names();
  if (std::find(names.begin(), names.end(), *s.campaign) != names.end()) return;
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  throw InputError("campaign '" + *s.campaign + "' is not in " + store.path() + "; it holds: " + (list.empty() ? "none" : list));
}

bool has_table(Store& store, const std::string& table) {
  Statement st = store.db().prepare("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?");
  st.bind(1, table);
  return st.step();
}

bool has_column(Store& store, const std::string& table, const std::string& column) {
  Statement st = store.db().prepare("SELECT 1 FROM pragma_table_info(?) WHERE name = ?");
  st.bind(1, table).bind(2, column);
  return st.step();
}

}  // namespace

Store open_store(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError("no campaign store at " + path);
  if (!is_sqlite_file(path)) throw InputError(path + " is not an SQLite database");
  try {
    return Store(path, Store::Access::Read);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(e.what());
  }
}

std::vector<ProtocolCheck> protocol_checks(Store& store, const Selection& sel) {
  check_campaign(store, sel);
  static const std::set<std::string> curve_quantities = {"phi", "mu", "inertial_number", "sigma_yy", "sigma_xy",
                                                         "shear_rate"};
  const std::string sql =
      "SELECT j.job_id, j.state_point_id, j.seed, json_extract(sp.scene, '$.protocol'), s.summary "
      "FROM jobs j JOIN state_points sp ON sp.state_point_id = j.state_point_id "
      "JOIN job_summaries s ON s.job_id = j.job_id WHERE j.state = 'done' "
      "AND json_extract(sp.scene, '$.protocol.type') IN ('fixed_normal_stress', 'fixed_shear_stress')" +
      campaign_filter(sel, "j.job_id") + " ORDER BY j.state_point_id, j.seed";
  Statement st = store.db().prepare(sql);
  if (sel.campaign) st.bind(1, *sel.campaign);
  std::vector<ProtocolCheck> out;
  while (st.step()) {
    ProtocolCheck c;
    c.job_id = st.text(0);
    c.state_point_id = st.text(1);
    c.seed = static_cast<std::uint64_t>(st.integer(2));
    const nlohmann::json protocol = nlohmann::json::parse(st.text(3));
    const campaign::ProtocolParameters pp = campaign::protocol_parameters(protocol);
    if (pp.type == "fixed_normal_stress" && protocol.contains("shear_rate") && protocol["shear_rate"].is_number())
      c.shear_rate = protocol["shear_rate"].get<double>();
    const nlohmann::json summary = nlohmann::json::parse(st.text(4));
    c.protocol = pp.type;
    c.quantity = pp.held_stress();
    c.set_point = pp.held_set_point();
    if (summary.contains(c.quantity) && summary[c.quantity].is_object()) {
      const nlohmann::json& q = summary[c.quantity];
      if (q.contains("mean") && q["mean"].is_number()) c.mean = q["mean"].get<double>();
      if (q.contains("stderr") && q["stderr"].is_number()) c.stderr_ = q["stderr"].get<double>();
    }
    if (summary.contains("drifting") && summary["drifting"].is_array())
      for (const auto& d : summary["drifting"])
        if (d.is_string() && curve_quantities.count(d.get<std::string>())) c.drifting.push_back(d.get<std::string>());
    std::ostringstream why;
    why << std::setprecision(3);
    const double off = c.mean / c.set_point - 1;
    if (!std::isfinite(off)) {
      why << c.quantity << " has no measured mean";
    } else if (std::fabs(off) > kSetPointTolerance &&
               !(std::fabs(c.mean - c.set_point) <= kSetPointSigmas * (std::isfinite(c.stderr_) ? c.stderr_ : 0.0))) {
      why << c.quantity << " = " << c.mean << " +- " << c.stderr_ << " is " << (off > 0 ? "+" : "") << 100 * off
          << " % off its set point " << c.set_point << " (more than 1 % and "
          << (c.stderr_ > 0 ? std::fabs(c.mean - c.set_point) / c.stderr_ : INFINITY) << " standard errors)";
    }
    if (!c.drifting.empty()) {
      if (why.tellp() > 0) why << "; ";
      why << "still drifting:";
      for (const std::string& d : c.drifting) {
        why << " " << d;
        // How sure: the drift test's p-value, or the t of the older fixed |t| > 3 rule, whose
        // false alarms are a few per cent (docs/analysis.md).
        const nlohmann::json* trend = summary.contains(d) && summary[d].is_object() && summary[d].contains("trend")
                                          ? &summary[d]["trend"] : nullptr;
        if (trend && trend->contains("p_value") && (*trend)["p_value"].is_number())
          why << " (p = " << (*trend)["p_value"].get<double>() << ")";
        else if (trend && trend->contains("t_statistic") && (*trend)["t_statistic"].is_number())
          why << " (t = " << (*trend)["t_statistic"].get<double>() << ": |t| > 3, the rule of summaries before 2026-12-21)";
      }
    }
    c.reason = why.str();
    c.held = c.reason.empty();
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<StatePoint> load_state_points(Store& store, const Selection& sel) {
  check_campaign(store, sel);
  std::set<std::string> unheld;
  if (!sel.keep_unheld)
    for (const ProtocolCheck& c : protocol_checks(store, sel))
      if (!c.held) unheld.insert(c.job_id);
  const std::string sql =
      "SELECT j.job_id, j.state_point_id, sp.scene, r.quantity, r.mean, r.stderr "
      "FROM jobs j JOIN state_points sp ON sp.state_point_id = j.state_point_id "
      "JOIN results r ON r.job_id = j.job_id WHERE j.state = 'done' "
      "AND r.quantity IN ('mu', 'inertial_number', 'viscous_number', 'phi', 'sigma_xy', 'sigma_yy', 'shear_rate', 'z')" +
      campaign_filter(sel, "j.job_id") + " ORDER BY j.state_point_id, j.seed, j.job_id";
  Statement st = store.db().prepare(sql);
  if (sel.campaign) st.bind(1, *sel.campaign);

  struct Acc {
    StatePoint p;
    nlohmann::json scene;
    std::map<std::string, std::vector<std::pair<double, double>>> q;  // quantity -> (mean, stderr) per job
  };
  std::map<std::string, Acc> acc;
  std::vector<std::string> order;
  while (st.step()) {
    const std::string job = st.text(0), sp = st.text(1);
    if (unheld.count(job)) continue;
    auto it = acc.find(sp);
    if (it == acc.end()) {
      Acc a;
      a.p.state_point_id = sp;
      a.scene = nlohmann::json::parse(st.text(2));
      const campaign::ProtocolParameters pp = campaign::protocol_parameters(a.scene);
      a.p.protocol = pp.type;
      a.p.set_shear_rate = pp.shear_rate;
      a.p.set_sigma_yy = pp.sigma_yy;
      a.p.set_phi = pp.phi;
      a.p.set_sigma_xy = pp.sigma_xy;
      it = acc.emplace(sp, std::move(a)).first;
      order.push_back(sp);
    }
    Acc& a = it->second;
    if (a.p.job_ids.empty() || a.p.job_ids.back() != job) a.p.job_ids.push_back(job);
    const double mean = st.is_null(4) ? NAN : st.real(4), se = st.is_null(5) ? NAN : st.real(5);
    a.q[st.text(3)].emplace_back(mean, se);
  }
  if (acc.empty())
    throw InputError("no finished jobs in " + store.path() + (sel.campaign ? " for campaign " + *sel.campaign : "") +
                     (unheld.empty() ? std::string(" (grains campaign status shows what is pending or failed)")
                                     : " that held their protocol (" + std::to_string(unheld.size()) +
                                           " did not: grains analyse --what protocol)"));

  std::vector<StatePoint> out;
  std::set<std::string> materials;
  std::string first_material;
  for (const std::string& id : order) {
    Acc& a = acc[id];
    nlohmann::json material = a.scene;
    for (const char* k : {"protocol", "run", "observables", "threads"}) material.erase(k);
    if (material.contains("particles")) material["particles"].erase("seed");
    const std::string key = campaign::canonical_dump(material);
    if (materials.insert(key).second && materials.size() == 1) first_material = key;
    StatePoint& p = a.p;
    p.realisations = static_cast<int>(p.job_ids.size());
    auto combine = [&](const char* name) {
      const auto qt = a.q.find(name);
      if (qt == a.q.end()) return Value{NAN, NAN};
      const campaign::EnsembleStat e = campaign::ensemble_stat(qt->second, sel.error_rule);
      return e.n == 0 ? Value{NAN, NAN} : Value{e.mean, e.stderr_.value_or(NAN)};
    };
    p.mu = combine("mu");
    p.inertial_number = combine("inertial_number");
    p.phi = combine("phi");
    p.sigma_xy = combine("sigma_xy");
    p.sigma_yy = combine("sigma_yy");
    p.shear_rate = combine("shear_rate");
    p.z = combine("z");
    p.viscous_number = combine("viscous_number");
    out.push_back(p);
  }
  if (materials.size() > 1)
    throw InputError("the selected jobs of " + store.path() + " are of " + std::to_string(materials.size()) +
                     " different materials (scenes that differ outside protocol, run and observables); choose one "
                     "with --campaign");
  return out;
}

std::vector<double> job_series(Store& store, const std::string& job_id, const std::string& column, bool measured_only) {
  std::vector<double> out = stored_job_series(store, job_id, column, measured_only);
  if (out.empty())
    throw InputError("no " + std::string(measured_only ? "measured " : "") + "time series rows for job " + job_id +
                     " in " + store.path() + " (store.timeseries = \"none\" keeps none)");
  return out;
}

std::vector<double> stored_job_series(Store& store, const std::string& job_id, const std::string& column,
                                      bool measured_only) {
  if (!has_column(store, "timeseries", column))
    throw InputError("the time series in " + store.path() + " have no column '" + column +
                     "' (was the campaign run with store.timeseries = \"none\"?)");
  std::string sql = "SELECT \"" + column + "\" FROM timeseries WHERE job_id = ?";
  if (measured_only) sql += " AND measured = 1";
  sql += " ORDER BY row";
  Statement st = store.db().prepare(sql);
  st.bind(1, job_id);
  std::vector<double> out;
  while (st.step())
    if (!st.is_null(0)) out.push_back(st.real(0));
  return out;
}

double job_sample_strain(Store& store, const std::string& job_id) {
  const nlohmann::json scene = store.job_scene(job_id);
  return scene["run"].value("sample_every_strain", 0.01);
}

ProfileSeries load_profiles(Store& store, const std::string& job_id, const std::string& axis, const std::string& column) {
  static const std::set<std::string> columns = {"shear_rate", "inertial_number", "sigma_xy", "sigma_yy",
                                                "phi", "velocity_x", "count"};
  if (!columns.count(column))
    throw InputError("unknown profile column '" + column +
                     "'; allowed: shear_rate, inertial_number, sigma_xy, sigma_yy, phi, velocity_x, count");
  if (axis != "y" && axis != "z") throw InputError("unknown profile axis '" + axis + "'; allowed: y, z");
  if (!has_table(store, "profiles"))
    throw InputError(store.path() + " has no profiles table (made by a grains without banding profiles)");
  Statement st = store.db().prepare("SELECT strain, measured, bin, position, \"" + column +
                                    "\" FROM profiles WHERE job_id = ? AND axis = ? ORDER BY row");
  st.bind(1, job_id).bind(2, axis);
  ProfileSeries s;
  s.job_id = job_id;
  s.axis = axis;
  int max_bin = -1;
  std::vector<int> bins;
  std::vector<double> strain;
  std::vector<int> measured;
  while (st.step()) {
    strain.push_back(st.real(0));
    measured.push_back(static_cast<int>(st.integer(1)));
    bins.push_back(static_cast<int>(st.integer(2)));
    s.position.push_back(st.is_null(3) ? NAN : st.real(3));
    s.values.push_back(st.is_null(4) ? NAN : st.real(4));
    max_bin = std::max(max_bin, bins.back());
  }
  if (bins.empty())
    throw InputError("job " + job_id + " has no " + axis + " profiles in " + store.path() +
                     " (its scene needs observables.profiles with axis " + axis + " or both)");
  s.bins = max_bin + 1;
  if (bins.size() % s.bins != 0) throw InputError("job " + job_id + ": incomplete profile rows in " + store.path());
  for (std::size_t r = 0; r < bins.size(); r += s.bins) {
    s.strain.push_back(strain[r]);
    s.measured.push_back(measured[r]);
  }
  return s;
}

std::vector<std::pair<std::string, std::string>> jobs_with_profiles(Store& store, const Selection& sel) {
  check_campaign(store, sel);
  std::vector<std::pair<std::string, std::string>> out;
  if (!has_table(store, "profiles")) return out;
  Statement st = store.db().prepare("SELECT DISTINCT p.job_id, p.axis FROM profiles p JOIN jobs j ON j.job_id = p.job_id "
                                    "WHERE j.state = 'done'" +
                                    campaign_filter(sel, "p.job_id") + " ORDER BY p.job_id, p.axis");
  if (sel.campaign) st.bind(1, *sel.campaign);
  while (st.step()) out.emplace_back(st.text(0), st.text(1));
  return out;
}

std::string resolve_job(Store& store, const std::string& prefix) {
  Statement st = store.db().prepare("SELECT job_id FROM jobs WHERE substr(job_id, 1, length(?1)) = ?1 LIMIT 2");
  st.bind(1, prefix);
  std::vector<std::string> ids;
  while (st.step()) ids.push_back(st.text(0));
  if (ids.empty()) throw InputError("no job " + prefix + " in " + store.path());
  if (ids.size() > 1) throw InputError("job id prefix " + prefix + " is ambiguous in " + store.path() + "; give more digits");
  return ids.front();
}

}  // namespace grains::analysis
