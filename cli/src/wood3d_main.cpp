// SPDX-License-Identifier: AGPL-3.0-or-later
// `wood3d`: the command-line face of the appliance. Each command adds its
// own options (cli/src/*_command.cpp); the error of the one that ran is
// printed once, here, with a non-zero exit (2 for bad arguments).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <vector>

#include "command_line.h"

namespace {

int report(const wood3d::Status& s) {
  if (s.is_ok()) return 0;
  std::fprintf(stderr, "wood3d: error: %s\n", s.to_string().c_str());
  return s.code() == wood3d::ErrorCode::kInvalidArgument ? 2 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  namespace cli = wood3d::cli;
  CLI::App app{"wood3d: serial microscope sections of wood to finite element meshes"};
  app.require_subcommand(1);
  const std::vector<cli::Command> commands = {cli::add_simulate(app), cli::add_process(app), cli::add_ctl(app),
                                              cli::add_mesh(app),     cli::add_analyze(app), cli::add_phantom(app),
                                              cli::add_anatomy(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  for (const cli::Command& c : commands)
    if (c.subcommand->parsed()) return report(c.run());
  return 0;
}
