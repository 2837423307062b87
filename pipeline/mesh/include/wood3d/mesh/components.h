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
  // Components so far (of everything pushed).
  std::size_t count();
  std::size_t layers() const { return layers_; }

 private:
  std::int32_t find(std::int32_t a);
  void unite(std::int32_t a, std::int32_t b);

  int nx_, ny_;
  bool full_;  // 26-connectivity
  std::size_t layers_ = 0;
  std::vector<std::int32_t> parent_;    // global union-find over per-layer components
  std::vector<std::int32_t> previous_;  // global id per pixel of the last layer, -1 void
  std::vector<std::int32_t> current_;
  std::vector<std::int32_t> local_;     // per-pixel union-find inside one layer
};

std::size_t count_components(const LabelGrid& grid, int connectivity);

}  // namespace wood3d::mesh
