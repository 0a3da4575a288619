// grains: simulator and ensemble manager for dense granular rheology.
// One executable with subcommands; every level answers --help.
#include <iostream>

#include "app/commands.hpp"
#include "core/error.hpp"
#include "version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"grains: dense granular rheology, dry and wet (see README.md)"};
  app.set_version_flag("--version", std::string(grains::kVersion) + " (" + grains::kGitVersion + ")");
  app.require_subcommand(1);
  grains::cli::Action action;
  grains::cli::add_run_command(app, action);
  grains::cli::add_campaign_commands(app, action);
  grains::cli::add_analysis_commands(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; a bad command line is bad input (README "Exit status"), not
    // CLI11's own codes (105, 106, ...).
    return app.exit(e) == 0 ? grains::exit_code::done : grains::exit_code::bad_input;
  }
  try {
    return action ? action() : grains::exit_code::done;
  } catch (const grains::Interrupted& e) {
    std::cerr << "grains: " << e.what() << "\n";
    return grains::exit_code::stopped_by(e.signal);
  } catch (const grains::InputError& e) {
    std::cerr << "grains: " << e.what() << "\n";
    return grains::exit_code::bad_input;
  } catch (const grains::InstabilityError& e) {
    std::cerr << "grains: unstable: " << e.what() << "\n";
    return grains::exit_code::unstable;
  } catch (const grains::CheckpointError& e) {
    std::cerr << "grains: checkpoint: " << e.what() << "\n";
    return grains::exit_code::checkpoint_refused;
  } catch (const std::exception& e) {
    std::cerr << "grains: error: " << e.what() << "\n";
    return grains::exit_code::internal_error;
  }
}
