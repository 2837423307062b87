// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The hex mesh of a session grown while the operator cuts: each segmented
// section, as the pipeline worker appends it to the volume, is binned and
// pushed (as `subdivide` layers) into the streaming hex mesher, which writes
// OUT/mesh.inp through a temporary that appears at finish(). Memory is one
// layer; a restarted daemon re-feeds the stored sections and so rebuilds
// the mesh from the start, as it does the volume.
//
// Thread: the pipeline worker's only.
#include <filesystem>
#include <memory>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/status.h"
#include "wood3d/mesh/hex_mesher.h"
#include "wood3d/mesh/resample.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::daemon {

struct LiveMeshConfig {
  bool enabled = false;
  int bin = 4;        // in-plane binning of the masks
  int subdivide = 0;  // layers per section; 0: nearest to cubic voxels
};

class LiveHexMesh {
 public:
  LiveHexMesh(LiveMeshConfig config, std::filesystem::path output);
  // One section's mask (CV_8UC1, non-zero = wall) with the volume's spacing.
  Status push(const cv::Mat& mask, const pipeline::Spacing& spacing);
  // Publishes the mesh file; the report of what it holds.
  Result<mesh::HexReport> finish();
  int sections() const { return sections_; }

 private:
  LiveMeshConfig config_;
  std::filesystem::path output_;
  std::unique_ptr<mesh::MeshSink> sink_;
  std::optional<mesh::StreamingHexPipeline> mesher_;
  int width_ = 0, height_ = 0, subdivide_ = 1;
  int sections_ = 0;
  std::vector<std::uint8_t> slice_;
  mesh::BinCounts bin_counts_;
};

}  // namespace wood3d::daemon
