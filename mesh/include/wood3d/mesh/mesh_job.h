// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// One meshing job, as `wood3d mesh` (cli/src/mesh_command.cpp) and wood3dd's
// POST /v1/sessions/<id>/mesh (daemon/src/mesh_service.cpp) run it: a label
// volume (a uint8 NRRD, 0 = void, nonzero = wall) into a finite element mesh,
//   type hex     voxel hexahedra, streamed layer by layer (C3D8 / C3D8I);
//                with smooth N, built whole and its boundary smoothed
//   type tet     TetGen quality tetrahedra of the voxel boundary (C3D4 / C3D10)
//   type octree  2:1-balanced adaptive hexahedra with hanging-node ties
// and a report beside it (FILE.report.json: counts, components before and
// after, volumes, element quality, the histogram as FILE.quality.png).
// The output file appears complete or not at all.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::mesh {

struct MeshOptions {
  std::filesystem::path volume;
  std::filesystem::path output;
  std::string type = "hex";       // hex | tet | octree
  std::string format;             // inp | cdb | msh | vtu; empty: from the output's extension
  std::optional<pipeline::Roi> roi;  // in volume voxels; empty: all
  int bin = 1;                    // in-plane binning
  std::string bin_rule = "preserve";  // preserve | majority
  int subdivide = 0;              // layers per section; 0: the nearest to cubic voxels
  bool lumen = false;             // hex: lumen as a second material
  bool quadratic = false;         // tet: 10-node
  double max_edge_um = 0.0;       // tet: size bound (0: none)
  int refine = 1;                 // elements per voxel edge (same solid, finer mesh)
  int max_level = 4;              // octree: coarsest leaf 2^max_level voxels
  std::string balance = "face";   // octree: face | full (edges and corners too)
  int surface_level = -1;         // octree: coarsest leaf at the surface (-1: no limit)
  bool incompatible_modes = false;  // hex/octree in .inp: C3D8I
  bool orientation = false;       // write *ORIENTATION (L along the stack)
  int smooth = 0;                 // hex: Taubin boundary smoothing iterations (0: off); builds the whole mesh
  double smooth_min_jacobian = 0.2;  // hex --smooth: every element keeps at least this scaled Jacobian
  double max_memory_gib = 0.0;    // refuse meshes estimated above this; 0: 3/4 of available memory
  std::vector<long long> wall_labels;  // stored values that are wall; empty: every nonzero value
  bool force = false;             // replace an existing output
  bool isolate_tetgen = true;
};

struct MeshSummary {
  std::string type;
  std::size_t nodes = 0, elements = 0;
  std::size_t components_input = 0;   // of the volume as read (26-connected), before binning
  std::size_t components_before = 0;  // after binning, before the connection rule (26-connected)
  std::size_t components_after = 0;   // of the mesh (elements sharing a node)
  std::uint64_t repaired_voxels = 0;
  double voxel_volume_mm3 = 0.0, mesh_volume_mm3 = 0.0;
  double seconds = 0.0;
  std::filesystem::path report;
};

Status run_mesh(const MeshOptions& options, MeshSummary* summary = nullptr);

}  // namespace wood3d::mesh
