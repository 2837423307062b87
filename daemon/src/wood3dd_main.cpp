// SPDX-License-Identifier: AGPL-3.0-or-later
// wood3dd --config FILE [--data-dir DIR]: the acquisition daemon.
// wood3dd --check-config FILE: validate a bench's configuration and devices.
#include <cstdio>

#include <CLI/CLI.hpp>

#include "config_check.h"
#include "station_daemon.h"

int main(int argc, char** argv) {
  CLI::App app{"wood3dd: the wood3d acquisition daemon (foot pedal, microtome, camera, pipeline)"};
  wood3d::daemon::DaemonOptions o;
  std::string data_dir, check;
  CLI::Option* config = app.add_option("--config", o.config, "TOML configuration (config/sim.toml: the simulated station)");
  app.add_option("--data-dir", data_dir, "where sessions are stored (overrides [storage] data_dir)");
  app.add_option("--check-config", check,
                 "validate FILE and the devices it names (one frame, the settings read back, what the device "
                 "cannot apply); no session")
      ->excludes(config);
  CLI11_PARSE(app, argc, argv);
  if (!check.empty()) {
    const wood3d::Status st = wood3d::daemon::check_config(check, stdout);
    if (!st.is_ok()) {
      std::fprintf(stderr, "wood3dd: check-config: %s\n", st.to_string().c_str());
      return 1;
    }
    return 0;
  }
  if (o.config.empty()) {
    std::fprintf(stderr, "wood3dd: --config FILE is required (or --check-config FILE)\n");
    return 2;
  }
  if (!data_dir.empty()) o.data_dir = data_dir;
  const wood3d::Status st = wood3d::daemon::run_daemon(o);
  if (!st.is_ok()) {
    std::fprintf(stderr, "wood3dd: %s\n", st.to_string().c_str());
    return 1;
  }
  return 0;
}
