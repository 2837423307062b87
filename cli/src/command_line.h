// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Each command's command line, written beside the command: its options on a
// CLI11 subcommand, and what runs once they are parsed (the arguments
// checked by the command's own *_options or validate, the command run, its
// one-line result printed). main only dispatches.

#include <functional>

#include "wood3d/base/status.h"

namespace CLI {
class App;
}

namespace wood3d::cli {

struct Command {
  CLI::App* subcommand = nullptr;
  std::function<Status()> run;
};

Command add_simulate(CLI::App& app);
Command add_process(CLI::App& app);
Command add_ctl(CLI::App& app);
Command add_mesh(CLI::App& app);
Command add_analyze(CLI::App& app);
Command add_phantom(CLI::App& app);
Command add_anatomy(CLI::App& app);

}  // namespace wood3d::cli
