// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// `wood3d phantom`: the exact label volume of a simulated specimen as NRRD,
// without camera or pipeline: the ground truth for meshing and mechanics.

#include <cstdint>
#include <filesystem>
#include <string>

#include "wood3d/base/status.h"

namespace wood3d::cli {

struct PhantomOptions {
  std::string specimen = "honeycomb";
  std::uint64_t seed = 1;
  std::string size = "160,160,8";     // nx,ny,nz voxels
  std::string voxel = "1,1,1";        // µm
  double offset_x_um = 0, offset_y_um = 0;  // the window's centre on the specimen
  std::filesystem::path output;
  bool force = false;
};

Status run_phantom(const PhantomOptions& options);

}  // namespace wood3d::cli
