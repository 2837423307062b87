// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// `wood3d ctl`: the client of wood3dd's control API. With --data-dir it finds
// the daemon's URL and token file there (DATA_DIR/control.json); otherwise
// --url and --token-file. Prints the daemon's JSON answer on stdout.
#include <filesystem>
#include <string>

#include "wood3d/base/status.h"

namespace wood3d::cli {

struct CtlOptions {
  std::string command;  // status | start | stop | finish | sessions
  std::filesystem::path data_dir;
  std::string url;
  std::filesystem::path token_file;
  std::filesystem::path cacert;  // an https URL's certificate (with --data-dir: control.json names it)
  std::string species, specimen, notes;  // for start
};

Status run_ctl(const CtlOptions& options);

}  // namespace wood3d::cli
