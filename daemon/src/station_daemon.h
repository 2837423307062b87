// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// wood3dd's main job: open or resume the session, run the station turn by
// turn until the operator (or the simulated script) is done or SIGTERM
// comes, feed the pipeline thread, and finish the session.
#include <filesystem>
#include <optional>

#include "wood3d/base/status.h"

namespace wood3d::daemon {

struct DaemonOptions {
  std::filesystem::path config;
  std::optional<std::filesystem::path> data_dir;  // overrides [storage] data_dir
};

Status run_daemon(const DaemonOptions& options);

}  // namespace wood3d::daemon
