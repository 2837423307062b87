// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// A label NRRD's voxel spacing from its header alone (the data is not read):
// for a caller that needs the spacing of a volume it does not load.

#include <filesystem>

#include "wood3d/base/status.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::pipeline {

// The header read_nrrd would accept, checked as it checks it; errors name
// the file and the field.
Result<Spacing> read_nrrd_spacing(const std::filesystem::path& path);

}  // namespace wood3d::pipeline
