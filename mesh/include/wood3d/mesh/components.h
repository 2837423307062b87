// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Connected solid components of a label volume, counted layer by layer so
// that the streaming hex path can report them without holding the stack.
// Every mesh type must preserve this count: a wall fragment the mesher
// dropped, or two fragments it fused, is a different specimen.
//
// Connectivity: 6 (faces only) or 26 (faces, edges and corners). wood3d
// meshes a volume only after `make_well_composed` (well_composed.h), after
// which the two counts agree; before it, 26 is the count that the repair
// preserves.

#include <cstdint>
#include <span>
#include <vector>

#include "wood3d/mesh/label_grid.h"

namespace wood3d::mesh {

class ComponentCounter {
 public:
  ComponentCounter(int nx, int ny, int connectivity);  // 6 or 26
  void push_layer(std::span<const std::uint8_t> slice);
  // Components of everything pushed so far.
  std::size_t count() const { return count_; }
  std::size_t layers() const { return layers_; }

 private:
  // A run of solid voxels in one row: [x0, x1), with its union-find id.
  struct Run {
    std::int32_t y, x0, x1, id;
  };
  std::int32_t find(std::int32_t a);
  void unite(std::int32_t a, std::int32_t b);
  // Joins every run of `row` with the runs of `other` it touches.
  void join_rows(std::span<const Run> row, std::span<const Run> other, bool diagonal);

  int nx_, ny_;
  bool full_;  // 26-connectivity
  std::size_t layers_ = 0;
  // Components = runs created - successful unions. The union-find holds
  // only the last layer's runs (compacted after each layer), so memory is
  // one layer's runs however deep the stack.
  std::size_t count_ = 0;
  std::vector<std::int32_t> parent_;
  std::vector<Run> previous_, current_;
  std::vector<std::int32_t> previous_rows_, current_rows_;  // first run of each row, ny + 1 entries
  std::vector<std::int32_t> remap_;
};

std::size_t count_components(const LabelGrid& grid, int connectivity);

}  // namespace wood3d::mesh
