// SPDX-License-Identifier: AGPL-3.0-or-later
#include "live_mesh.h"

#include <cmath>

#include "wood3d/base/file_util.h"
#include "wood3d/mesh/export.h"
#include "wood3d/mesh/resample.h"

namespace wood3d::daemon {

LiveHexMesh::LiveHexMesh(LiveMeshConfig config, std::filesystem::path output)
    : config_(config), output_(std::move(output)) {
  // A daemon killed while meshing leaves its temporaries (".mesh.inp.tmp-PID-N"
  // and the streamed elements' ".mesh.inp.elements.tmp-PID-N") behind; the
  // resumed session rebuilds the mesh from the stored sections, so earlier
  // temporaries are only litter.
  std::error_code ec;
  const std::string prefixes[] = {staged_prefix(output_), staged_prefix(mesh::inp_stream_side_file(output_))};
  for (const auto& entry : std::filesystem::directory_iterator(output_.parent_path(), ec)) {
    const std::string name = entry.path().filename().string();
    for (const std::string& prefix : prefixes)
      if (name.rfind(prefix, 0) == 0) std::filesystem::remove(entry.path(), ec);
  }
}

Status LiveHexMesh::push(const cv::Mat& mask, const pipeline::Spacing& spacing) {
  if (mask.type() != CV_8UC1) return internal_error("live mesh: masks must be CV_8UC1");
  if (!mesher_) {
    width_ = mask.cols;
    height_ = mask.rows;
    const double bx = spacing.x_um * config_.bin;
    subdivide_ = config_.subdivide > 0 ? config_.subdivide : std::max(1, static_cast<int>(std::lround(spacing.z_um / bx)));
    mesh::Provenance p;
    p.add("software", "wood3dd live mesh");
    p.add("units", "length mm");
    p.add("input_spacing_um", std::to_string(spacing.x_um) + "," + std::to_string(spacing.y_um) + "," + std::to_string(spacing.z_um));
    p.add("bin", std::to_string(config_.bin) + " (preserve)");
    p.add("subdivide", std::to_string(subdivide_));
    auto sink = mesh::open_inp_stream(output_, p);
    if (!sink.is_ok()) return sink.status();
    sink_ = std::move(*sink);
    const mesh::VoxelSize voxel{spacing.x_um * config_.bin, spacing.y_um * config_.bin, spacing.z_um / subdivide_};
    mesher_.emplace((width_ + config_.bin - 1) / config_.bin, (height_ + config_.bin - 1) / config_.bin, voxel,
                    mesh::HexOptions{}, *sink_);
  }
  if (mask.cols != width_ || mask.rows != height_) {
    return internal_error("live mesh: section " + std::to_string(sections_) + " is " + std::to_string(mask.cols) + " x " +
                          std::to_string(mask.rows) + ", the first was " + std::to_string(width_) + " x " + std::to_string(height_));
  }
  slice_.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_));
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* row = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < width_; ++x) slice_[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x)] = row[x] != 0 ? 1 : 0;
  }
  const auto binned = mesh::bin_slice(slice_, width_, height_, config_.bin, mesh::BinRule::kPreserve, bin_counts_);
  for (int k = 0; k < subdivide_; ++k) {
    if (Status s = mesher_->push_layer(binned); !s) return s;
  }
  ++sections_;
  return Status::ok();
}

Result<mesh::HexReport> LiveHexMesh::finish() {
  if (!mesher_) return failed_precondition("live mesh: no section was meshed");
  return mesher_->finish();
}

}  // namespace wood3d::daemon
