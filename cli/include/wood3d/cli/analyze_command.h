// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// `wood3d analyze`: uniaxial compression of a mesh with CalculiX (see
// mesh/analysis.h for the boundary conditions). Writes into DIR (default:
// MESH.analysis/) the deck job.inp, ccx's own files, displacement.vtu (the
// mesh with its displacement field) and result.json (reaction, apparent
// modulus, its ratio to the solid's, solver warnings).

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

}  // namespace wood3d::cli
