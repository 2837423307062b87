// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// wood3dd --check-config FILE: the first command a lab runs on a new bench.
// Validates the configuration (every key, as a start would), opens the
// devices it names (camera, GPIO chip and lines), configures the camera,
// takes one frame and reads back what the device applied, and lists the
// settings the device cannot apply (applied in software, recorded in every
// section's sidecar). Opens no session and writes nothing.
#include <cstdio>
#include <filesystem>

#include "wood3d/base/status.h"

namespace wood3d::daemon {

// The report goes to `out`; an error names the file, the key, the value or
// the device (`wood3dd.toml: camera.device: open /dev/video7: No such file or directory`).
Status check_config(const std::filesystem::path& path, std::FILE* out);

}  // namespace wood3d::daemon
