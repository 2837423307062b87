// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/hex_mesher.h"

#include <algorithm>

#include "wood3d/mesh/well_composed.h"

namespace wood3d::mesh {

HexMesher::HexMesher(int nx, int ny, VoxelSize voxel, HexOptions options, MeshSink& sink)
    : nx_(nx), ny_(ny), voxel_(voxel), options_(options), sink_(sink),
      plane_below_(static_cast<std::size_t>(nx + 1) * static_cast<std::size_t>(ny + 1), 0),
      plane_above_(plane_below_.size(), 0) {}

// Nodes of the plane between `below` and `above` (either may be empty at the
// ends of the stack): every grid point that a meshed voxel touches.
Status HexMesher::make_plane(std::span<const std::uint8_t> below, std::span<const std::uint8_t> above) {
  const auto w = static_cast<std::size_t>(nx_);
  const auto pw = w + 1;
  const double dx = voxel_.x_um / 1000.0, dy = voxel_.y_um / 1000.0;
  const double z = static_cast<double>(counts_.layers) * voxel_.z_um / 1000.0;
  std::fill(plane_above_.begin(), plane_above_.end(), 0);
  points_.clear();
  auto touched = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= nx_ || y >= ny_) return false;
    const std::size_t i = static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x);
    return (!below.empty() && meshed(below[i])) || (!above.empty() && meshed(above[i]));
  };
  for (int j = 0; j <= ny_; ++j) {
    for (int i = 0; i <= nx_; ++i) {
      if (!(touched(i - 1, j - 1) || touched(i, j - 1) || touched(i - 1, j) || touched(i, j))) continue;
      plane_above_[static_cast<std::size_t>(j) * pw + static_cast<std::size_t>(i)] = next_node_++;
      points_.push_back({i * dx, j * dy, z});
    }
  }
  counts_.nodes += points_.size();
  return points_.empty() ? Status::ok() : sink_.add_nodes(points_);
}

// Elements of one layer between plane_below_ and plane_above_.
Status HexMesher::emit_layer(std::span<const std::uint8_t> labels) {
  const auto w = static_cast<std::size_t>(nx_);
  const auto pw = w + 1;
  wall_.clear();
  lumen_.clear();
  for (int y = 0; y < ny_; ++y) {
    for (int x = 0; x < nx_; ++x) {
      const std::uint8_t v = labels[static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)];
      if (!meshed(v)) continue;
      const std::size_t p = static_cast<std::size_t>(y) * pw + static_cast<std::size_t>(x);
      auto& out = v != 0 ? wall_ : lumen_;
      const NodeId ids[8] = {plane_below_[p], plane_below_[p + 1], plane_below_[p + pw + 1], plane_below_[p + pw],
                             plane_above_[p], plane_above_[p + 1], plane_above_[p + pw + 1], plane_above_[p + pw]};
      out.insert(out.end(), ids, ids + 8);
    }
  }
  counts_.wall_elements += wall_.size() / 8;
  counts_.lumen_elements += lumen_.size() / 8;
  if (!wall_.empty()) {
    if (Status s = sink_.add_elements(ElementType::kHex8, Material::kWall, wall_); !s) return s;
  }
  if (!lumen_.empty()) {
    if (Status s = sink_.add_elements(ElementType::kHex8, Material::kLumen, lumen_); !s) return s;
  }
  return Status::ok();
}

Status HexMesher::push_layer(std::span<const std::uint8_t> labels) {
  if (labels.size() != static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_)) {
    return invalid_argument("hex mesher: layer " + std::to_string(counts_.layers) + " has " +
                            std::to_string(labels.size()) + " voxels, expected " + std::to_string(nx_) + " x " +
                            std::to_string(ny_));
  }
  if (Status s = make_plane(previous_, labels); !s) return s;
  // plane_above_ now holds the plane just made, plane_below_ the one under
  // `previous_`: the layer below is complete.
  if (counts_.layers > 0) {
    if (Status s = emit_layer(previous_); !s) return s;
  }
  plane_below_.swap(plane_above_);
  previous_.assign(labels.begin(), labels.end());
  ++counts_.layers;
  return Status::ok();
}

Status HexMesher::finish() {
  if (counts_.layers == 0) return invalid_argument("hex mesher: no layers");
  if (Status s = make_plane(previous_, {}); !s) return s;
  if (Status s = emit_layer(previous_); !s) return s;
  return sink_.finish();
}

StreamingHexPipeline::StreamingHexPipeline(int nx, int ny, VoxelSize voxel, HexOptions options, MeshSink& sink)
    : nx_(nx), ny_(ny), voxel_(voxel), mesher_(nx, ny, voxel, options, sink),
      before_(nx, ny, 26), after_(nx, ny, 6) {}

Status StreamingHexPipeline::push_layer(std::span<const std::uint8_t> labels) {
  before_.push_layer(labels);
  current_.assign(labels.begin(), labels.end());
  for (auto& v : current_) v = v != 0 ? 1 : 0;
  report_.repaired_voxels += repair_layer(below_, current_, nx_, ny_);
  after_.push_layer(current_);
  if (Status s = mesher_.push_layer(current_); !s) return s;
  below_.swap(current_);
  return Status::ok();
}

Result<HexReport> StreamingHexPipeline::finish() {
  if (Status s = mesher_.finish(); !s) return s;
  report_.counts = mesher_.counts();
  report_.components_before = before_.count();
  report_.components_after = after_.count();
  report_.solid_volume_mm3 = static_cast<double>(report_.counts.wall_elements) * voxel_.x_um * voxel_.y_um *
                             voxel_.z_um * 1e-9;
  return report_;
}

}  // namespace wood3d::mesh
