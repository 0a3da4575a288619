#include "campaign/status.hpp"

#include <algorithm>
#include <cstdlib>
#include <iomanip>
#include <set>
#include <sstream>

#include "campaign/job_outputs.hpp"
#include "campaign/slurm.hpp"
#include "campaign/text_table.hpp"
#include "core/duration_text.hpp"

namespace grains::campaign {

namespace {
std::string indent_lines(const std::string& text, const std::string& indent) {
  std::string out = indent;
  for (char c : text) {
    out += c;
    if (c == '\n') out += indent;
  }
  return out;
}
// "  strain 6.31/11.00 (measure), 4.7e+03 steps/s, ETA 35m, mu 0.373 +- 0.002": what the run
// wrote in its progress file, if it has written one yet.
std::string progress_text(const std::string& path) {
  const std::optional<nlohmann::json> p = read_progress(path);
  if (!p || !p->is_object() || !(*p)["strain"].is_number() || !(*p)["target_strain"].is_number()) return "";
  std::ostringstream o;
  o << "\n      strain " << std::fixed << std::setprecision(2) << (*p)["strain"].get<double>() << "/"
    << (*p)["target_strain"].get<double>() << std::defaultfloat << std::setprecision(3);
  if ((*p)["phase"].is_string()) o << " (" << (*p)["phase"].get<std::string>() << ")";
  if ((*p)["steps_per_second"].is_number()) o << ", " << (*p)["steps_per_second"].get<double>() << " steps/s";
  if ((*p)["eta_seconds"].is_number() && (*p)["eta_seconds"].get<double>() >= 0)
    o << ", ETA " << duration_text((*p)["eta_seconds"].get<double>());
  if (p->contains("estimates") && (*p)["estimates"].is_object())
    for (const auto& [q, e] : (*p)["estimates"].items())
      if (e.is_object() && e["mean"].is_number() && e["stderr"].is_number())
        o << ", " << q << " " << e["mean"].get<double>() << " +- " << e["stderr"].get<double>();
  return o.str();
}
}  // namespace

std::string status_report(Store& store, const std::optional<CampaignSpec>& spec, std::size_t max_listed) {
  std::ostringstream o;
  std::vector<std::optional<std::string>> scopes;
  if (spec) scopes.emplace_back(spec->name);
  else
    for (const std::string& n : store.campaign_names()) scopes.emplace_back(n);
  if (scopes.empty()) scopes.emplace_back(std::nullopt);

  std::vector<StateCounts> counts;
  for (const auto& campaign : scopes) {
    counts.push_back(store.counts(campaign));
    const StateCounts& c = counts.back();
    o << "campaign " << (campaign ? *campaign : std::string("(none registered)")) << " in " << store.path() << ": "
      << c.total << " jobs\n";
    TextTable t;
    t.header = {"done", "running", "pending", "failed", "total"};
    t.right_align.assign(5, true);
    t.rows.push_back({std::to_string(c.get(job_state::done)), std::to_string(c.get(job_state::running)),
                      std::to_string(c.get(job_state::pending)), std::to_string(c.get(job_state::failed)),
                      std::to_string(c.total)});
    o << t.render("  ");
    if (spec && static_cast<std::int64_t>(spec->job_count()) != c.total)
      o << "  the campaign file describes " << spec->job_count() << " jobs; the store lists " << c.total
        << " for it (grains campaign run updates the list)\n";
  }

  // Running jobs and whether their campaign process (or SLURM task) is still there.
  std::size_t listed = 0;
  const std::vector<HeldJob> held = store.held_jobs();
  std::optional<std::map<std::pair<long, int>, std::string>> queue, accounting;
  std::string queue_error;
  std::map<std::string, int> slurm_states;
  if (std::any_of(held.begin(), held.end(), [](const HeldJob& h) { return is_slurm_owner(h.owner); })) {
    try {
      queue = slurm_queue();
    } catch (const std::exception& e) {
      queue_error = e.what();
    }
    std::set<long> arrays;
    for (const HeldJob& h : held)
      if (is_slurm_owner(h.owner)) arrays.insert(h.owner.pid);
    accounting = slurm_accounting(std::vector<long>(arrays.begin(), arrays.end()));
  }
  auto slurm_state = [&](const HeldJob& h) -> std::string {
    const std::pair<long, int> key{h.owner.pid, std::atoi(h.owner.start.c_str())};
    if (queue) {
      const auto q = queue->find(key);
      if (q != queue->end()) return q->second;
    }
    if (accounting) {
      const auto a = accounting->find(key);
      if (a != accounting->end() && slurm_state_final(a->second)) return a->second + ", not collected";
    }
    return queue ? "ended, not collected" : "squeue unavailable";
  };
  for (const HeldJob& h : held)
    if (is_slurm_owner(h.owner)) ++slurm_states[slurm_state(h)];
  if (!slurm_states.empty()) {
    o << "on SLURM:";
    const char* sep = " ";
    for (const auto& [state, n] : slurm_states) {
      o << sep << n << " " << state;
      sep = ", ";
    }
    o << " (grains campaign collect ingests the ended ones)\n";
    if (!queue_error.empty()) o << "  " << queue_error << "\n";
  }
  if (!held.empty()) o << "running:\n";
  for (const HeldJob& h : held) {
    if (listed++ == max_listed) {
      o << "  ... and " << held.size() - max_listed << " more\n";
      break;
    }
    const std::optional<JobRow> row = store.job(h.id);
    const Liveness lv = liveness(h.owner);
    const std::string progress = progress_text(store.job_dir(h.id) + "/" + job_files::progress);
    if (is_slurm_owner(h.owner)) {
      o << "  " << h.id.substr(0, 12) << "  " << (row ? point_text(*row) : "") << "  SLURM task "
        << h.owner.host.substr(6) << " (" << slurm_state(h) << ")" << progress << "\n";
      continue;
    }
    o << "  " << h.id.substr(0, 12) << "  " << (row ? point_text(*row) : "") << "  campaign process " << h.owner.pid
      << " on " << h.owner.host
      << (lv == Liveness::Alive  ? " (running)"
          : lv == Liveness::Gone ? " (gone: the next campaign run recovers it)"
                                 : " (another host: if that machine is gone, campaign run --host-gone " + h.owner.host +
                                       " takes it over)")
      << (lv == Liveness::Gone ? "" : progress) << "\n";
  }

  for (std::size_t k = 0; k < scopes.size(); ++k) {
    const auto& campaign = scopes[k];
    const std::int64_t n_failed = counts[k].get(job_state::failed);
    if (n_failed == 0) continue;
    o << "failed" << (campaign ? " (" + *campaign + ")" : "") << ": " << n_failed << " job" << (n_failed == 1 ? "" : "s");
    if (n_failed > static_cast<std::int64_t>(max_listed)) o << ", the " << max_listed << " most recent";
    o << "\n";
    for (const JobRow& row : store.failures(campaign, max_listed)) {
      o << "  " << row.id.substr(0, 12) << "  " << point_text(row) << "  attempts " << row.attempts << "\n";
      if (row.error) o << indent_lines(*row.error, "      ") << "\n";
    }
  }
  return o.str();
}

}  // namespace grains::campaign
