#pragma once
// Subcommands of the grains executable. Each add_* registers its subcommand(s) on the app
// and, when one is chosen on the command line, stores the action to run in `action`.
#include <functional>

#include <CLI/CLI.hpp>

namespace grains::cli {

using Action = std::function<int()>;

void add_run_command(CLI::App& app, Action& action);       // app/cmd_run.cpp
void add_campaign_commands(CLI::App& app, Action& action);  // app/cmd_campaign.cpp: campaign, query
void add_analysis_commands(CLI::App& app, Action& action);  // app/cmd_analysis.cpp: analyse, plot

}  // namespace grains::cli
