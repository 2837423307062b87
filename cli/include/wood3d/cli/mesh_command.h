// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// `wood3d mesh`: the options of wood3d/mesh/mesh_job.h from the command line.

#include "wood3d/mesh/mesh_job.h"

namespace wood3d::cli {

using mesh::MeshOptions;
using mesh::MeshSummary;
using mesh::run_mesh;

}  // namespace wood3d::cli
