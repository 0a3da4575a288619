// grains campaign / grains query: the campaign manager's commands (campaign/).
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>

#include "app/commands.hpp"
#include "campaign/campaign_spec.hpp"
#include "campaign/cost_model.hpp"
#include "campaign/process_identity.hpp"
#include "campaign/query.hpp"
#include "campaign/scheduler.hpp"
#include "campaign/slurm.hpp"
#include "campaign/status.hpp"
#include "campaign/store.hpp"
#include "campaign/text_table.hpp"
#include "core/duration_text.hpp"
#include "core/error.hpp"
#include "run/summary.hpp"

namespace grains::cli {

namespace {

using namespace grains::campaign;

struct CampaignArgs {
  std::string path, db, model, out;
  int cores = 0, particles = 2000;
  int jobs = 0, threads = 0, max_attempts = 0;
  std::vector<std::string> hosts_gone;
  bool quiet = false;
  std::string format = "table";
  bool ids_only = false;
  // submit
  bool slurm = false, dry_run = false;
  std::string partition, time_limit, account, grains;
  std::vector<std::string> sbatch_args;
  int jobs_per_task = 1, cpus_per_task = 0, max_running = 0, signal_seconds = 300;
};

struct QueryArgs {
  std::string db, campaign, error_rule = "larger";
  std::vector<std::string> where, columns;
  bool ensemble = false;
  std::string format = "table";
};

bool is_sqlite_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char header[16] = {};
  in.read(header, sizeof header);
  return in.gcount() == 16 && std::string(header, 15) == "SQLite format 3";
}

std::string existing_store(const std::string& path, const std::string& hint) {
  if (!std::filesystem::exists(path))
    throw InputError("no campaign store at " + path + (hint.empty() ? "" : " yet (" + hint + ")"));
  if (!is_sqlite_file(path)) throw InputError(path + " is not an SQLite database");
  return path;
}


int campaign_run(const CampaignArgs& a) {
  const CampaignSpec spec = load_campaign_file(a.path);
  ResourceOverrides ov;
  if (a.jobs > 0) ov.concurrent_jobs = a.jobs;
  if (a.threads > 0) ov.threads_per_job = a.threads;
  if (a.max_attempts > 0) ov.max_attempts = a.max_attempts;
  SchedulerOptions options = scheduler_options(spec, ov, available_cores());
  options.progress = !a.quiet;
  options.progress_every_seconds = ::isatty(2) ? 5 : 15;  // fewer lines in a log file
  for (const std::string& h : a.hosts_gone) {
    if (h == host_name())
      throw InputError("--host-gone " + h + " is this host, whose campaign processes are checked directly (a dead one's "
                       "jobs are taken over without it)");
    if (h.rfind("slurm:", 0) == 0)
      throw InputError("--host-gone " + h + " names a SLURM task: grains campaign collect ingests what SLURM tasks left");
  }
  options.hosts_gone = a.hosts_gone;
  const std::string db = a.db.empty() ? spec.database_path() : a.db;
  Store store(db, Store::Access::Write);
  const RegisterReport reg = store.register_campaign(spec);
  if (!a.quiet)
    std::cerr << "[campaign " << spec.name << "] " << reg.jobs << " jobs (" << spec.state_point_count()
              << " state points x " << spec.seeds.size() << " seeds), " << reg.added << " new in the store\n";
  Scheduler scheduler(store, spec, options);
  const RunReport r = scheduler.run();
  const std::int64_t done = r.counts.get(job_state::done), failed = r.counts.get(job_state::failed);
  std::cout << "campaign " << spec.name << ": " << done << "/" << r.counts.total << " jobs done";
  if (failed) std::cout << ", " << failed << " failed";
  std::cout << " (" << r.started << " runs started in " << duration_text(r.wall_seconds) << ")\n";
  if (r.stop_signal)
    std::cout << "stopped by a signal: run the same command again to continue where it stopped\n";
  else if (failed)
    std::cout << "failures and their errors: grains campaign status " << a.path << "\n";
  if (done > 0) std::cout << "results: grains query " << db << " --ensemble\n";
  return r.exit_code();
}

int campaign_submit(const CampaignArgs& a) {
  if (!a.slurm) throw InputError("campaign submit: name the cluster's scheduler: --slurm (the only one so far)");
  const CampaignSpec spec = load_campaign_file(a.path);
  SlurmOptions o;
  o.partition = a.partition;
  o.account = a.account;
  o.time_limit = a.time_limit;
  o.sbatch_args = a.sbatch_args;
  o.jobs_per_task = a.jobs_per_task;
  o.threads_per_job = a.cpus_per_task > 0 ? a.cpus_per_task : spec.resources.threads_per_job;
  o.max_running = a.max_running;
  o.signal_seconds = a.signal_seconds;
  o.checkpoint_minutes = spec.resources.checkpoint_minutes;
  o.max_attempts = a.max_attempts > 0 ? a.max_attempts : 3;
  o.executable = a.grains.empty() ? current_executable() : std::filesystem::absolute(a.grains).string();
  o.dry_run = a.dry_run;
  if (!a.time_limit.empty()) slurm_time_seconds(a.time_limit);  // the form, before anything is written
  const std::string db = a.db.empty() ? spec.database_path() : a.db;
  Store store(db, Store::Access::Write);
  const RegisterReport reg = store.register_campaign(spec);
  const SubmitReport r = submit_to_slurm(store, spec, o, std::cerr);
  const CollectReport& c = r.collected;
  if (c.done + c.failed + c.interrupted + c.refused_checkpoints > 0)
    std::cout << "collected first: " << c.done << " done, " << c.failed << " failed, " << c.interrupted
              << " interrupted (to resume)\n";
  if (a.dry_run) {
    for (const std::string& f : r.scripts) {
      std::ifstream in(f);
      std::cout << in.rdbuf();
    }
    std::cout << "dry run: " << r.jobs << " jobs in " << r.tasks << " array tasks, script "
              << (r.scripts.empty() ? std::string("(none)") : r.scripts.front())
              << "; nothing submitted or claimed (submitting it by hand would run jobs the store does not know are running)\n";
    return 0;
  }
  if (r.jobs == 0) {
    std::cout << "campaign " << spec.name << ": nothing to submit (" << reg.jobs << " jobs";
    if (c.queued + c.running) std::cout << ", " << c.queued << " queued and " << c.running << " running on SLURM";
    std::cout << "; grains campaign status " << a.path << ")\n";
    return 0;
  }
  std::cout << "campaign " << spec.name << ": submitted " << r.jobs << " jobs in " << r.tasks << " array task" << (r.tasks == 1 ? "" : "s") << " as SLURM job";
  for (long id : r.array_job_ids) std::cout << " " << id;
  std::cout << " (" << r.scripts.front() << (r.scripts.size() > 1 ? ", ..." : "") << ")\n"
            << "then: grains campaign collect " << a.path << " (ingests finished jobs; run it as often as you like)\n";
  return 0;
}

int campaign_collect(const CampaignArgs& a) {
  const CampaignSpec spec = load_campaign_file(a.path);
  const std::string db = a.db.empty() ? spec.database_path() : a.db;
  existing_store(db, "grains campaign submit " + a.path + " creates it");
  Store store(db, Store::Access::Write);
  if (!store.campaign_spec(spec.name)) throw InputError("campaign " + spec.name + " is not in " + db + " (submit it first)");
  const CollectReport c = collect_from_slurm(store, spec, &std::cerr);
  const StateCounts n = store.counts(spec.name);
  std::cout << "campaign " << spec.name << ": collected " << c.done << " done, " << c.failed << " failed, "
            << c.interrupted << " interrupted (the next submit resumes them), " << c.refused_checkpoints
            << " checkpoints refused; still on SLURM: " << c.queued << " queued, " << c.running << " running; store: "
            << n.get(job_state::done) << "/" << n.total << " done\n";
  return 0;
}

int campaign_status(const CampaignArgs& a) {
  std::optional<CampaignSpec> spec;
  std::string db = a.path;
  if (!is_sqlite_file(a.path)) {
    spec = load_campaign_file(a.path);
    db = a.db.empty() ? spec->database_path() : a.db;
    existing_store(db, "grains campaign run " + a.path + " creates it");
  }
  Store store(db, Store::Access::Read);
  if (spec && !store.campaign_spec(spec->name)) {
    std::cout << "campaign " << spec->name << " is not in " << db << " yet (" << spec->job_count() << " jobs)\n";
    return 0;
  }
  std::cout << status_report(store, spec);
  return 0;
}

// Summaries written before the calibrated drift test, tested again from their job
// directories' time series (the runs themselves are not repeated).
int campaign_retest_drift(const CampaignArgs& a) {
  std::optional<std::string> campaign;
  std::string db = a.path;
  if (!is_sqlite_file(a.path)) {
    const CampaignSpec spec = load_campaign_file(a.path);
    db = a.db.empty() ? spec.database_path() : a.db;
    campaign = spec.name;
  }
  existing_store(db, "");
  Store store(db, a.dry_run ? Store::Access::Read : Store::Access::Write);
  TextTable t;
  t.header = {"job_id", "seed", "drifting_before", "drifting_after", "result"};
  t.right_align = {false, true, false, false, false};
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& x : v) s += (s.empty() ? "" : ",") + x;
    return s.empty() ? std::string("-") : s;
  };
  int retested = 0, changed = 0, current = 0, no_series = 0, refused = 0;
  for (const Store::StoredSummary& j : store.done_summaries(campaign)) {
    if (has_calibrated_drift_test(j.summary)) {
      ++current;
      continue;
    }
    const std::string csv = store.job_dir(j.id) + "/timeseries.csv";
    if (!std::filesystem::exists(csv)) {
      ++no_series;
      t.rows.push_back({j.id.substr(0, 12), std::to_string(j.seed), "", "", "skipped: no " + csv});
      continue;
    }
    try {
      const DriftRetest r = retest_drift(j.summary, read_measured_samples(csv));
      if (!a.dry_run) store.replace_summary(j.id, r.summary);
      ++retested;
      changed += r.before != r.after;
      t.rows.push_back({j.id.substr(0, 12), std::to_string(j.seed), list(r.before), list(r.after),
                        std::string(a.dry_run ? "would retest" : "retested") + (r.before != r.after ? "" : ", same list")});
    } catch (const InputError& e) {
      ++refused;
      t.rows.push_back({j.id.substr(0, 12), std::to_string(j.seed), "", "", std::string("refused: ") + e.what()});
    }
  }
  if (!t.rows.empty()) std::cout << t.render();
  std::cout << retested << (a.dry_run ? " would be retested" : " retested") << " (" << changed
            << " with another drifting list), " << current << " already with the calibrated test, " << no_series
            << " without a time series here, " << refused << " refused\n";
  return refused > 0 ? 2 : 0;  // the others are updated
}

int campaign_expand(const CampaignArgs& a) {
  // Jobs are printed as they are made (for_each_job), so 10^5 of them need no 10^5 scenes.
  const CampaignSpec spec = load_campaign_file(a.path);
  const std::vector<const Axis*> axes = spec.axes();
  std::vector<std::string> header = {"job_id"};
  for (const Axis* ax : axes) header.push_back(ax->name);
  header.push_back("seed");
  if (a.ids_only) {
    for_each_job(spec, [](Job&& j) { std::cout << j.id << "\n"; });
    return 0;
  }
  if (a.format == "json") {
    bool first = true;
    std::cout << "[";
    for_each_job(spec, [&](Job&& j) {
      const nlohmann::json row = {{"job_id", j.id}, {"state_point_id", j.state_point_id}, {"parameters", j.parameters},
                                  {"seed", j.seed}, {"scene", j.scene}};
      std::cout << (first ? "\n" : ",\n") << row.dump(2);
      first = false;
    });
    std::cout << "\n]\n";
    return 0;
  }
  auto row_of = [&](const Job& j, bool full_id) {
    std::vector<std::string> r = {full_id ? j.id : j.id.substr(0, 12)};
    for (const Axis* ax : axes) r.push_back(j.parameters[ax->path].dump());
    r.push_back(std::to_string(j.seed));
    return r;
  };
  if (a.format == "csv") {
    for (std::size_t k = 0; k < header.size(); ++k) std::cout << (k ? "," : "") << csv_field(header[k]);
    std::cout << "\n";
    for_each_job(spec, [&](Job&& j) {
      const std::vector<std::string> r = row_of(j, true);
      for (std::size_t k = 0; k < r.size(); ++k) std::cout << (k ? "," : "") << csv_field(r[k]);
      std::cout << "\n";
    });
    return 0;
  }
  TextTable t;
  t.header = header;
  t.right_align.assign(header.size(), false);
  for_each_job(spec, [&](Job&& j) { t.rows.push_back(row_of(j, false)); });
  std::cout << "campaign " << spec.name << ": " << t.rows.size() << " jobs (" << spec.state_point_count()
            << " state points x " << spec.seeds.size() << " seeds), in run order; store " << spec.database_path() << "\n";
  std::cout << t.render();
  return 0;
}

int campaign_plan(const CampaignArgs& a) {
  const CampaignSpec spec = load_campaign_file(a.path);
  const std::vector<Job> jobs = expand(spec);
  const CostModel model = CostModel::load(a.model);
  const int cores = a.cores > 0 ? a.cores : available_cores();
  ResourceOverrides ov;
  if (a.threads > 0) ov.threads_per_job = a.threads;
  if (a.jobs > 0) ov.concurrent_jobs = a.jobs;
  const SchedulerOptions o = scheduler_options(spec, ov, cores);
  // Jobs already done in the store (when there is one) are not to be run again.
  std::set<std::string> done;
  const std::string db = a.db.empty() ? spec.database_path() : a.db;
  if (std::filesystem::exists(db) && is_sqlite_file(db)) {
    Store store(db, Store::Access::Read);
    std::set<std::string> unfinished;
    for (const JobRow& r : store.unfinished_jobs(spec.name)) unfinished.insert(r.id);
    if (store.campaign_spec(spec.name))
      for (const Job& j : jobs)
        if (!unfinished.count(j.id)) done.insert(j.id);
  }
  nlohmann::json per_job = nlohmann::json::array();
  std::vector<double> walls, walls_left;
  double total = 0, left = 0;
  const std::vector<const Axis*> axes = spec.axes();
  std::vector<std::vector<std::string>> rows;
  for (const Job& j : jobs) {
    nlohmann::json scene = j.scene;
    scene["threads"] = o.threads_per_job;
    const auto c = predict_cost(model, scene);
    if (!c) throw InputError("invalid campaign: job " + j.id + " has no shear rate or time step to plan with");
    total += c->cpu_seconds;
    walls.push_back(c->wall_seconds);
    const bool is_done = done.count(j.id) > 0;
    if (!is_done) {
      left += c->cpu_seconds;
      walls_left.push_back(c->wall_seconds);
    }
    per_job.push_back({{"job_id", j.id}, {"parameters", j.parameters}, {"seed", j.seed}, {"done", is_done},
                       {"steps", c->steps.prepare + c->steps.run}, {"phi", c->phi},
                       {"ns_per_particle_step", c->ns_per_particle_step}, {"cpu_seconds", c->cpu_seconds}});
    std::vector<std::string> r = {j.id.substr(0, 12)};
    for (const Axis* ax : axes) r.push_back(j.parameters[ax->path].dump());
    r.push_back(std::to_string(j.seed));
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", c->steps.prepare + c->steps.run);
    r.push_back(buf);
    std::snprintf(buf, sizeof buf, "%.3f", c->phi);
    r.push_back(buf);
    std::snprintf(buf, sizeof buf, "%.1f", c->cpu_seconds);
    r.push_back(buf);
    r.push_back(is_done ? "done" : "");
    rows.push_back(std::move(r));
  }
  const double wall = scheduled_wall_seconds(walls, o.concurrent_jobs);
  const double wall_left = scheduled_wall_seconds(walls_left, o.concurrent_jobs);
  if (a.format == "json") {
    const nlohmann::json out = {{"campaign", spec.name}, {"jobs", per_job}, {"total_cpu_seconds", total},
                                {"remaining_cpu_seconds", left}, {"wall_seconds", wall}, {"remaining_wall_seconds", wall_left},
                                {"cores", cores}, {"concurrent_jobs", o.concurrent_jobs}, {"threads_per_job", o.threads_per_job},
                                {"cost_model", model.source}, {"cost_model_host", model.host},
                                {"cost_model_calibrated_utc", model.calibrated_utc}};
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::vector<std::string> header = {"job_id"};
  for (const Axis* ax : axes) header.push_back(ax->name);
  for (const char* h : {"seed", "steps", "phi", "cpu_s", ""}) header.push_back(h);
  TextTable t;
  t.header = header;
  t.right_align.assign(header.size(), true);
  t.right_align[0] = false;
  t.rows = std::move(rows);
  std::cout << t.render();
  std::cout << "campaign " << spec.name << ": " << jobs.size() << " jobs, " << total / 3600.0 << " CPU-hours in all ("
            << duration_text(total) << "); " << duration_text(wall) << " of wall time on " << o.concurrent_jobs << " x "
            << o.threads_per_job << " cores";
  if (!done.empty())
    std::cout << "; " << done.size() << " done in " << db << ", " << left / 3600.0 << " CPU-hours and "
              << duration_text(wall_left) << " to go";
  std::cout << "\ncost model: " << model.source
            << (model.source == "reference" ? " (the reference machine; grains campaign calibrate measures this one)" : "")
            << ", calibrated " << model.calibrated_utc << " on " << model.host << "\n";
  return 0;
}

int campaign_calibrate(const CampaignArgs& a) {
  const std::string out = a.out.empty() ? CostModel::default_path() : a.out;
  if (out.empty()) throw InputError("--out: no default location (HOME is not set); allowed: a file path");
  const CostModel m = calibrate(a.particles, a.quiet ? nullptr : &std::cerr);
  std::filesystem::path p(out);
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  std::ofstream f(out);
  f << m.to_json().dump(2) << "\n";
  if (!f) throw InputError("cannot write " + out);
  std::cout << m.to_json().dump(2) << "\nwrote " << out << "\n";
  return 0;
}

int query(const QueryArgs& a) {
  existing_store(a.db, "");
  Store store(a.db, Store::Access::Read);
  QueryOptions o;
  o.where = a.where;
  o.columns = a.columns;
  o.ensemble = a.ensemble;
  o.error_rule = parse_ensemble_error(a.error_rule);
  o.format = a.format;
  if (!a.campaign.empty()) o.campaign = a.campaign;
  std::cout << format_query(run_query(store, o), a.format);
  return 0;
}

}  // namespace

void add_campaign_commands(CLI::App& app, Action& action) {
  auto args = std::make_shared<CampaignArgs>();
  CLI::App* campaign = app.add_subcommand("campaign", "run, inspect and expand campaigns: grids of scenes x seeds (docs/campaign.md)");
  campaign->require_subcommand(1);

  CLI::App* run = campaign->add_subcommand(
      "run", "run a campaign's unfinished jobs; running it again resumes (done jobs are skipped, interrupted ones continue)");
  run->add_option("campaign", args->path, "campaign JSON file (schemas/campaign.schema.json)")->required();
  run->add_option("--db", args->db, "SQLite store (default: the campaign's store.path or results/<name>.sqlite)");
  run->add_option("--jobs,-j", args->jobs, "concurrent jobs (default: campaign resources, else cores / threads)")
      ->check(CLI::Range(1, 1024));
  run->add_option("--threads,-t", args->threads, "threads per job (default: campaign resources, else 1)")->check(CLI::Range(1, 1024));
  run->add_option("--max-attempts", args->max_attempts, "a job that failed this many times is not started again (default 3)")
      ->check(CLI::Range(1, 100));
  run->add_option("--host-gone", args->hosts_gone,
                  "host whose campaign processes are gone (it crashed or was switched off): take over the jobs they hold "
                  "(repeat for several; campaign status names the hosts)")
      ->allow_extra_args(false);
  run->add_flag("--quiet,-q", args->quiet, "no progress lines");
  run->callback([&action, args] { action = [args] { return campaign_run(*args); }; });

  CLI::App* submit = campaign->add_subcommand(
      "submit", "submit a campaign's unfinished jobs to a cluster as a SLURM job array (docs/cluster.md); again: only what is unfinished");
  submit->add_option("campaign", args->path, "campaign JSON file (schemas/campaign.schema.json)")->required();
  submit->add_flag("--slurm", args->slurm, "submit with sbatch (required: the only cluster scheduler so far)");
  submit->add_option("--db", args->db, "SQLite store (default: the campaign's store.path or results/<name>.sqlite)");
  submit->add_option("--partition,-p", args->partition, "sbatch --partition");
  submit->add_option("--time", args->time_limit, "sbatch --time per array task: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS");
  submit->add_option("--account,-A", args->account, "sbatch --account");
  submit->add_option("--jobs-per-task,-k", args->jobs_per_task, "jobs each array task runs one after the other (default 1)")
      ->check(CLI::Range(1, 1000000));
  submit->add_option("--cpus-per-task,-c", args->cpus_per_task, "threads of each job, sbatch --cpus-per-task (default: campaign resources, else 1)")
      ->check(CLI::Range(1, 1024));
  submit->add_option("--max-running", args->max_running, "at most this many array tasks at once (sbatch --array=...%N)")
      ->check(CLI::Range(1, 1000000));
  submit->add_option("--signal-seconds", args->signal_seconds,
                     "warn each task this long before the time limit (sbatch --signal=B:USR1@S; default 300): it stops its run, which checkpoints")
      ->check(CLI::Range(10, 86400));
  submit->add_option("--max-attempts", args->max_attempts, "a job that failed this many times is not submitted again (default 3)")
      ->check(CLI::Range(1, 100));
  submit->add_option("--sbatch-arg", args->sbatch_args, "one more sbatch option for the script, e.g. --sbatch-arg=--mem=2G (repeat)")
      ->allow_extra_args(false);
  submit->add_option("--grains", args->grains, "the grains executable as the compute nodes see it (default: this one)");
  submit->add_flag("--dry-run", args->dry_run, "write and print the batch script; submit and claim nothing");
  submit->callback([&action, args] { action = [args] { return campaign_submit(*args); }; });

  CLI::App* collect = campaign->add_subcommand(
      "collect", "ingest what a campaign's SLURM tasks left: finished jobs into the store, failures with their errors, "
                 "interrupted runs back to pending (idempotent)");
  collect->add_option("campaign", args->path, "campaign JSON file")->required();
  collect->add_option("--db", args->db, "SQLite store (default: the campaign's store.path or results/<name>.sqlite)");
  collect->callback([&action, args] { action = [args] { return campaign_collect(*args); }; });

  CLI::App* status = campaign->add_subcommand("status", "job counts per state, running jobs and failures with their errors");
  status->add_option("campaign_or_db", args->path, "campaign JSON file or its SQLite store")->required();
  status->add_option("--db", args->db, "SQLite store of the campaign file (default: its store.path or results/<name>.sqlite)");
  status->callback([&action, args] { action = [args] { return campaign_status(*args); }; });

  CLI::App* retest = campaign->add_subcommand(
      "retest-drift",
      "test stored summaries written before the calibrated drift test again, from their job directories' time series "
      "(the sample count and means are checked; means and errors are kept; only the trends and the drifting list change)");
  retest->add_option("campaign_or_db", args->path, "campaign JSON file (its jobs only) or SQLite store (every done job)")->required();
  retest->add_option("--db", args->db, "SQLite store of the campaign file (default: its store.path or results/<name>.sqlite)");
  retest->add_flag("--dry-run", args->dry_run, "show what would change; write nothing");
  retest->footer("Exit status: 0 done, 2 a job's time series did not match its summary (refused and named; the others "
                 "are updated).");
  retest->callback([&action, args] { action = [args] { return campaign_retest_drift(*args); }; });

  CLI::App* expand_cmd = campaign->add_subcommand("expand", "list a campaign's jobs (ids, grid points, seeds) without running anything");
  expand_cmd->add_option("campaign", args->path, "campaign JSON file")->required();
  expand_cmd->add_option("--format", args->format, "table, csv or json (json includes each scene)")
      ->check(CLI::IsMember({"table", "csv", "json"}));
  expand_cmd->add_flag("--ids", args->ids_only, "only the job ids, one per line");
  expand_cmd->callback([&action, args] { action = [args] { return campaign_expand(*args); }; });

  CLI::App* plan = campaign->add_subcommand(
      "plan", "the campaign's cost before it runs: CPU seconds per job and in all, wall time on the cores (cost model)");
  plan->add_option("campaign", args->path, "campaign JSON file")->required();
  plan->add_option("--cores", args->cores, "cores to plan for (default: this machine's)")->check(CLI::Range(1, 1000000));
  plan->add_option("--jobs,-j", args->jobs, "concurrent jobs (default: campaign resources, else cores / threads)")
      ->check(CLI::Range(1, 1000000));
  plan->add_option("--threads,-t", args->threads, "threads per job (default: campaign resources, else 1)")->check(CLI::Range(1, 1024));
  plan->add_option("--model", args->model, "cost model file (default: grains campaign calibrate's, else the reference machine's)");
  plan->add_option("--db", args->db, "store whose done jobs are left out of the remaining time (default: the campaign's)");
  plan->add_option("--format", args->format, "table or json (per-job cpu_seconds and total_cpu_seconds)")
      ->check(CLI::IsMember({"table", "json"}));
  plan->callback([&action, args] { action = [args] { return campaign_plan(*args); }; });

  CLI::App* calib = campaign->add_subcommand(
      "calibrate", "measure this machine's cost model (short runs at four phi, N = 2000, wet and two threads; ~20 s)");
  calib->add_option("--out,-o", args->out, "where to write it (default: $GRAINS_COST_MODEL or ~/.config/grains/cost_model.json)");
  calib->add_option("--particles", args->particles, "particles of the calibration runs")->check(CLI::Range(200, 1000000));
  calib->add_flag("--quiet,-q", args->quiet, "no progress lines");
  calib->callback([&action, args] { action = [args] { return campaign_calibrate(*args); }; });

  auto q = std::make_shared<QueryArgs>();
  CLI::App* query_cmd = app.add_subcommand(
      "query",
      "jobs or ensemble averages from a campaign store, e.g.\n"
      "  grains query results/fig1.sqlite --where 'sigma_yy=1.6e-3' --columns shear_rate,I,mu,phi --ensemble");
  query_cmd->add_option("db", q->db, "SQLite store of a campaign (results/<name>.sqlite)")->required();
  query_cmd->add_option("--where,-w", q->where,
                        "filter NAME OP VALUE, OP one of = != < <= > >= (repeat, or join with 'and'); names: axis names, "
                        "seed, scene paths, results (mu, I, q.stderr, ...), job fields (state, job_id, ...)")
      ->allow_extra_args(false);  // one value per --where, so DB may follow
  query_cmd->add_option("--columns,-c", q->columns, "comma-separated columns (default: axes, seed, state and the main results)")
      ->allow_extra_args(false)
      ->delimiter(',');
  query_cmd->add_flag("--ensemble,-e", q->ensemble,
                      "one row per state point: mean over seeds, standard error across realisations, n");
  query_cmd->add_option("--error-rule", q->error_rule,
                        "--ensemble errors: larger (default: max of the scatter across realisations and the runs' own "
                        "errors, as grains analyse) or across (the scatter only; none for one realisation)")
      ->check(CLI::IsMember({"larger", "across"}));
  query_cmd->add_option("--format,-f", q->format, "table, csv or json")->check(CLI::IsMember({"table", "csv", "json"}));
  query_cmd->add_option("--campaign", q->campaign, "only this campaign's jobs (a store may hold several)");
  query_cmd->callback([&action, q] { action = [q] { return query(*q); }; });
}

}  // namespace grains::cli
