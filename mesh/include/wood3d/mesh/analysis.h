// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// A real solver in the loop: uniaxial compression of a meshed block with
// CalculiX (`ccx`), the way a testing machine measures apparent stiffness.
//
// Boundary conditions (symmetry on three faces, displacement on one): for
// compression along axis i, u_i = 0 on the face min_i and u_i = -strain *
// L_i on max_i; u_j = 0 on min_j and u_k = 0 on min_k. Every other face is
// free, so the block contracts and expands laterally as in a real test;
// for a homogeneous prism this gives the exact uniaxial field, so
// E_apparent / E_s is the solid fraction. Units: mm, MPa, N.
//
// The apparent modulus is the total reaction on the loaded face divided by
// the area of the block's bounding face and by the strain.

#include <filesystem>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

enum class LoadAxis : std::uint8_t { kX = 0, kY = 1, kZ = 2 };
Result<LoadAxis> parse_test(const std::string& name);  // "compression-x|y|z"

struct AnalysisOptions {
  LoadAxis axis = LoadAxis::kZ;
  double strain = 0.001;      // compressive, > 0
  double modulus_mpa = 10000.0;
  double poisson = 0.3;
  double lumen_modulus_fraction = 1e-6;  // a LUMEN set, when meshed, is nearly void
  std::string ccx = "ccx";
  // "direct" (SPOOLES, exact; ~4 min and 7 GB for 160k hexahedra) or
  // "iterative" (ccx's preconditioned CG: 12x faster there, but its
  // stopping rule left the modulus 1.5 % off: docs/meshes.md).
  std::string solver = "direct";
  int threads = 2;
};

struct AnalysisResult {
  double reaction_n = 0.0;        // total reaction on the loaded face (compressive, > 0)
  double area_mm2 = 0.0;
  double length_mm = 0.0;
  double apparent_modulus_mpa = 0.0;
  double relative_modulus = 0.0;  // apparent / solid
  double strain_energy_mj = 0.0;  // ccx's total internal energy, N mm
  double energy_modulus_mpa = 0.0;  // 2 U / (strain^2 V): must equal the apparent modulus (a check of the reaction)
  std::size_t nodes = 0, elements = 0;
  std::size_t loaded_nodes = 0;
  std::size_t floating_components = 0;  // held fixed: no symmetry face holds them in every direction
  std::vector<std::string> solver_warnings;  // lines of ccx's output that warn
  Mesh mesh;                                 // as read from the .inp
  std::vector<Point3> displacement;          // per node, mm
  double solver_seconds = 0.0;
  std::string solver;  // the solver that gave the result (direct falls back to iterative where SPOOLES aborts)
};

// Writes the deck into `work_dir` (created; the mesh is included, not
// copied), runs ccx there and reads its .dat.
Result<AnalysisResult> analyze(const std::filesystem::path& mesh_inp, const std::filesystem::path& work_dir,
                               const AnalysisOptions& options);

}  // namespace wood3d::mesh
