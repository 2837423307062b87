// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Each command's command line, written beside the command: its options on a
// CLI11 subcommand, and what runs once they are parsed (the arguments
// checked by the command's own *_options or validate, the command run, its
// one-line result printed). main only dispatches.

#include <functional>
#include <string>

#include "wood3d/base/status.h"

namespace CLI {
class App;
}

namespace wood3d::cli {

struct Command {
  CLI::App* subcommand = nullptr;
  std::function<Status()> run;
};

// An option's parsed value into `out`; the error, in the option's context
// (none when the parser's message names it already).
template <class T>
Status parse_into(const Result<T>& parsed, const std::string& option, T& out) {
  if (!parsed.is_ok()) return option.empty() ? parsed.status() : parsed.status().with_context(option);
  out = *parsed;
  return Status::ok();
}

// What a command that ends in a summary runs once parsed: the command into
// its summary, then the summary's one line on stdout.
template <class Options, class Summary>
Status run_and_print(const Options& options, Status (*run)(const Options&, Summary*),
                     void (*print)(const Options&, const Summary&)) {
  Summary done;
  WOOD3D_RETURN_IF_ERROR(run(options, &done));
  print(options, done);
  return Status::ok();
}

Command add_simulate(CLI::App& app);
Command add_process(CLI::App& app);
Command add_ctl(CLI::App& app);
Command add_mesh(CLI::App& app);
Command add_analyze(CLI::App& app);
Command add_phantom(CLI::App& app);
Command add_anatomy(CLI::App& app);

}  // namespace wood3d::cli
