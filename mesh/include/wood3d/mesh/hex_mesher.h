// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The voxel hex mesh, streamed layer by layer as sections arrive: each voxel
// of the meshed material becomes one 8-node hexahedron; voxels that share a
// grid point share its node (no duplicates). Memory is one layer of labels
// and two planes of node ids, whatever the number of layers.
//
// Layers must be well-composed against the one below (well_composed.h):
// then no two elements meet only along an edge or at a node. The mesher does
// not repair; `StreamingHexPipeline` below chains the repair, the component
// count and the mesher for callers that have raw layers.

#include <cstdint>
#include <span>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/mesh/components.h"
#include "wood3d/mesh/label_grid.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

struct HexOptions {
  bool with_lumen = false;  // also mesh void voxels, as material LUMEN
};

struct HexCounts {
  std::uint64_t nodes = 0;
  std::uint64_t wall_elements = 0;
  std::uint64_t lumen_elements = 0;
  std::uint64_t layers = 0;
};

class HexMesher {
 public:
  HexMesher(int nx, int ny, VoxelSize voxel, HexOptions options, MeshSink& sink);
  // One layer, nx x ny labels (0/1), bottom to top.
  Status push_layer(std::span<const std::uint8_t> labels);
  // Emits the top plane and the last layer, then finishes the sink.
  Status finish();
  const HexCounts& counts() const { return counts_; }

 private:
  Status make_plane(std::span<const std::uint8_t> below, std::span<const std::uint8_t> above);
  Status emit_layer(std::span<const std::uint8_t> labels);
  bool meshed(std::uint8_t label) const { return options_.with_lumen || label != 0; }

  int nx_, ny_;
  VoxelSize voxel_;
  HexOptions options_;
  MeshSink& sink_;
  HexCounts counts_;
  std::vector<std::uint8_t> previous_;   // the layer below the plane being built
  std::vector<NodeId> plane_below_;      // node ids of the plane under `previous_`, 0 = none
  std::vector<NodeId> plane_above_;
  std::vector<Point3> points_;           // scratch
  std::vector<NodeId> wall_, lumen_;     // scratch connectivity
  NodeId next_node_ = 1;
};

// Raw layers in; repair, components and the hex mesh out, in one pass.
struct HexReport {
  HexCounts counts;
  std::uint64_t repaired_voxels = 0;    // void voxels made solid by the connection rule
  std::size_t components_before = 0;    // 26-connected, of the layers as pushed
  std::size_t components_after = 0;     // 6-connected, of the layers as meshed
  double solid_volume_mm3 = 0.0;        // of the meshed wall
};

class StreamingHexPipeline {
 public:
  StreamingHexPipeline(int nx, int ny, VoxelSize voxel, HexOptions options, MeshSink& sink);
  Status push_layer(std::span<const std::uint8_t> labels);
  Result<HexReport> finish();

 private:
  int nx_, ny_;
  VoxelSize voxel_;
  HexMesher mesher_;
  ComponentCounter before_, after_;
  std::vector<std::uint8_t> below_, current_;
  HexReport report_;
};

}  // namespace wood3d::mesh
