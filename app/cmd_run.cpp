// grains run: one realisation of a scene.
#include <iostream>
#include <memory>

#include "app/commands.hpp"
#include "run/runner.hpp"
#include "scene/scene.hpp"

namespace grains::cli {

namespace {
struct RunArgs {
  std::string scene_path, out_dir;
  int threads = 0;
  bool quiet = false;
};

int run_scene(const RunArgs& a) {
  const Scene scene = load_scene_file(a.scene_path);
  RunOptions opt;
  opt.out_dir = a.out_dir;
  opt.threads = a.threads;
  opt.progress = !a.quiet;
  Runner runner(scene, opt);
  const nlohmann::json s = runner.run();
  std::cout << "summary (" << s["samples"] << " samples over the measured window):\n";
  for (const char* k : {"sigma_xy", "sigma_yy", "mu", "phi", "z"})
    std::cout << "  " << k << " = " << s[k]["mean"].get<double>() << " +- " << s[k]["stderr"].get<double>() << "\n";
  std::cout << "  steps/s = " << s["steps_per_second"].get<double>() << "\n";
  if (!a.out_dir.empty()) std::cout << "wrote " << a.out_dir << "/timeseries.csv and " << a.out_dir << "/summary.json\n";
  return 0;
}
}  // namespace

void add_run_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = app.add_subcommand("run", "run one realisation of a scene");
  run->add_option("scene", args->scene_path, "scene JSON file (schemas/scene.schema.json)")->required();
  run->add_option("--out,-o", args->out_dir, "output directory for timeseries.csv and summary.json");
  run->add_option("--threads,-t", args->threads, "OpenMP threads (overrides the scene's)")->check(CLI::Range(1, 1024));
  run->add_flag("--quiet,-q", args->quiet, "no progress line");
  run->callback([&action, args] { action = [args] { return run_scene(*args); }; });
}

}  // namespace grains::cli
