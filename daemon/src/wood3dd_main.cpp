// SPDX-License-Identifier: AGPL-3.0-or-later
// wood3dd --config FILE [--data-dir DIR]: the acquisition daemon.
#include <cstdio>

#include <CLI/CLI.hpp>

#include "station_daemon.h"

int main(int argc, char** argv) {
  CLI::App app{"wood3dd: the wood3d acquisition daemon (foot pedal, microtome, camera, pipeline)"};
  wood3d::daemon::DaemonOptions o;
  std::string data_dir;
  app.add_option("--config", o.config, "TOML configuration (config/sim.toml: the simulated station)")->required();
  app.add_option("--data-dir", data_dir, "where sessions are stored (overrides [storage] data_dir)");
  CLI11_PARSE(app, argc, argv);
  if (!data_dir.empty()) o.data_dir = data_dir;
  const wood3d::Status st = wood3d::daemon::run_daemon(o);
  if (!st.is_ok()) {
    std::fprintf(stderr, "wood3dd: %s\n", st.to_string().c_str());
    return 1;
  }
  return 0;
}
