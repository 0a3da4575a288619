// grains: simulator and ensemble manager for dense granular rheology.
// One executable with subcommands; every level answers --help.
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "core/error.hpp"
#include "run/runner.hpp"
#include "scene/scene.hpp"
#include "version.hpp"

namespace {

int cmd_run(const std::string& scene_path, const std::string& out, int threads, bool quiet) {
  const grains::Scene scene = grains::load_scene_file(scene_path);
  grains::RunOptions opt;
  opt.out_dir = out;
  opt.threads = threads;
  opt.progress = !quiet;
  grains::Runner runner(scene, opt);
  const nlohmann::json s = runner.run();
  auto show = [&](const char* k) {
    std::cout << "  " << k << " = " << s[k]["mean"].get<double>() << " +- " << s[k]["stderr"].get<double>() << "\n";
  };
  std::cout << "summary (" << s["samples"] << " samples over the measured window):\n";
  for (const char* k : {"sigma_xy", "sigma_yy", "mu", "phi", "z"}) show(k);
  std::cout << "  steps/s = " << s["steps_per_second"].get<double>() << "\n";
  if (!out.empty()) std::cout << "wrote " << out << "/timeseries.csv and " << out << "/summary.json\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"grains: dense granular rheology, dry and wet (see README.md)"};
  app.set_version_flag("--version", std::string(grains::kVersion) + " (" + grains::kGitVersion + ")");
  app.require_subcommand(1);

  CLI::App* run = app.add_subcommand("run", "run one realisation of a scene");
  std::string scene_path, out_dir;
  int threads = 0;
  bool quiet = false;
  run->add_option("scene", scene_path, "scene JSON file (schemas/scene.schema.json)")->required();
  run->add_option("--out,-o", out_dir, "output directory for timeseries.csv and summary.json");
  run->add_option("--threads,-t", threads, "OpenMP threads (overrides the scene's)")->check(CLI::Range(1, 1024));
  run->add_flag("--quiet,-q", quiet, "no progress line");

  CLI11_PARSE(app, argc, argv);
  try {
    if (run->parsed()) return cmd_run(scene_path, out_dir, threads, quiet);
  } catch (const grains::InputError& e) {
    std::cerr << "grains: " << e.what() << "\n";
    return 2;
  } catch (const grains::InstabilityError& e) {
    std::cerr << "grains: unstable: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "grains: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
