// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// `wood3d analyze`: uniaxial compression of a mesh with CalculiX (see
// mesh/analysis.h for the boundary conditions). Writes into DIR (default:
// MESH.analysis/) the deck job.inp, ccx's own files, displacement.vtu (the
// mesh with its displacement field) and result.json (reaction, apparent
// modulus, its ratio to the solid's, solver warnings).
//
// `wood3d phantom`: the exact label volume of a simulated specimen as NRRD,
// without camera or pipeline: the ground truth for meshing and mechanics.

#include <filesystem>
#include <string>

#include "wood3d/base/status.h"
#include "wood3d/mesh/analysis.h"

namespace wood3d::cli {

struct AnalyzeOptions {
  std::filesystem::path mesh;
  std::filesystem::path output;  // empty: MESH.analysis
  std::string test = "compression-z";
  mesh::AnalysisOptions analysis;
};

Status run_analyze(const AnalyzeOptions& options, mesh::AnalysisResult* result = nullptr);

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
