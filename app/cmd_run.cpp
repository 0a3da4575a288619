// grains run: one realisation of a scene, fresh or resumed from its checkpoint.
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.hpp"
#include "core/error.hpp"
#include "run/runner.hpp"
#include "run/stop_signals.hpp"
#include "scene/scene.hpp"
#include "scene/schema_validator.hpp"

namespace grains::cli {

namespace {
struct RunArgs {
  std::string scene_path, out_dir, resume_dir, progress_file;
  int threads = 0;
  std::int64_t seed = -1;  // -1: the scene's
  bool quiet = false;
  double checkpoint_minutes = 5;
};

void print_summary(const nlohmann::json& s, const std::string& dir) {
  std::cout << "outcome: " << s["outcome"].get<std::string>() << " (" << s["samples"] << " samples over "
            << s["measured_strain"].get<double>() << " strain)\n";
  for (const char* k : {"sigma_xy", "sigma_yy", "mu", "phi", "z", "inertial_number", "shear_rate"})
    std::cout << "  " << k << " = " << s[k]["mean"].get<double>() << " +- " << s[k]["stderr"].get<double>() << "\n";
  if (s.contains("set_point")) std::cout << "  set point: " << s["set_point"].dump() << "\n";
  if (!s["drifting"].empty()) std::cout << "  warning: still drifting over the measured window: " << s["drifting"].dump() << "\n";
  std::cout << "  steps/s = " << s["steps_per_second"].get<double>() << ", cpu seconds = " << s["cpu_seconds"].get<double>() << "\n";
  if (!dir.empty()) std::cout << "wrote " << dir << "/timeseries.csv and " << dir << "/summary.json\n";
}

int run_scene(const RunArgs& a) {
  RunOptions opt;
  opt.threads = a.threads;
  opt.progress = !a.quiet;
  opt.checkpoint_minutes = a.checkpoint_minutes;
  opt.progress_file = a.progress_file;
  install_stop_handlers();
  nlohmann::json summary;
  if (!a.resume_dir.empty()) {
    if (!a.scene_path.empty() || !a.out_dir.empty() || a.seed >= 0)
      throw InputError("--resume DIR takes the scene from DIR/scene.json; give no SCENE, --out or --seed with it");
    const std::string dir = a.resume_dir;
    if (std::filesystem::exists(dir + "/summary.json")) {
      std::cerr << "[grains] " << dir << " is already complete\n";
      print_summary(read_json_file(dir + "/summary.json", "summary"), dir);
      return 0;
    }
    const Scene scene = load_scene_file(dir + "/scene.json");
    opt.out_dir = dir;
    Runner runner(scene, opt);
    if (std::filesystem::exists(Runner::checkpoint_path(dir))) {
      summary = runner.resume();
    } else {
      std::cerr << "[grains] no checkpoint in " << dir << ": starting from the beginning\n";
      summary = runner.run();
    }
    print_summary(summary, dir);
    return 0;
  }
  if (a.scene_path.empty()) throw InputError("grains run: give a SCENE file (or --resume DIR)");
  Scene scene;
  if (a.seed >= 0) {  // one scene file for every realisation of a state point (SLURM array tasks)
    nlohmann::json doc = read_json_file(a.scene_path, "scene");
    if (!doc.is_object()) throw InputError(a.scene_path + ": a scene is a JSON object");
    if (!doc.contains("particles") || !doc["particles"].is_object()) doc["particles"] = nlohmann::json::object();
    doc["particles"]["seed"] = a.seed;
    scene = load_scene(doc);
  } else {
    scene = load_scene_file(a.scene_path);
  }
  opt.out_dir = a.out_dir;
  Runner runner(scene, opt);
  summary = runner.run();
  print_summary(summary, a.out_dir);
  return 0;
}
}  // namespace

void add_run_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "run one realisation of a scene (or resume one)");
  run->add_option("scene", args->scene_path, "scene JSON file (schemas/scene.schema.json)");
  run->add_option("--out,-o", args->out_dir,
                  "output directory: scene.json, timeseries.csv, summary.json, checkpoint.bin");
  run->add_option("--resume,-r", args->resume_dir, "continue the run in DIR from its checkpoint");
  run->add_option("--threads,-t", args->threads, "OpenMP threads (overrides the scene's)")->check(CLI::Range(1, 1024));
  run->add_option("--seed", args->seed, "particles.seed (overrides the scene's; not with --resume)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{9007199254740991}));
  run->add_option("--checkpoint-minutes", args->checkpoint_minutes,
                  "minutes between periodic checkpoints (0: only on SIGINT/SIGTERM); default 5")
      ->check(CLI::Range(0.0, 1e6));
  run->add_option("--progress-file", args->progress_file,
                  "rewrite this file with a JSON progress record (phase, strain, target_strain, steps, "
                  "steps_per_second, eta_seconds)");
  run->add_flag("--quiet,-q", args->quiet, "no progress line");
  run->footer(
      "Exit status: 0 done (summary.json written), 1 internal error, 2 bad input, 3 the run went unstable\n"
      "(diagnosis on stderr and in DIR/failure.txt), 4 checkpoint refused, 128+signal after SIGINT/SIGTERM\n"
      "(checkpoint written; continue with --resume DIR).");
  run->callback([&action, args] { action = [args] { return run_scene(*args); }; });
}

}  // namespace grains::cli
