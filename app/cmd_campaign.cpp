// grains campaign / grains query: the campaign manager's commands (campaign/).
#include "app/commands.hpp"

namespace grains::cli {

void add_campaign_commands(CLI::App& app, Action& action) {
  (void)app;
  (void)action;
}

}  // namespace grains::cli
