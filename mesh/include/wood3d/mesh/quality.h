// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The quality report written next to every mesh: how big it is, whether it
// is in one piece, and how good its elements are. Hexahedra are judged by
// the scaled Jacobian (the smallest over the eight corners of the corner's
// three unit edge vectors' determinant: 1 for a cube, <= 0 inverted), and
// tetrahedra (the corners of tet10s) by the radius-edge ratio (circumradius
// over shortest edge: 0.612 for the regular tetrahedron; TetGen's -q bound)
// and the smallest of their six dihedral angles (70.53 degrees at best).

#include <cstddef>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

// One per-element measure over a mesh, with a fixed-range histogram.
struct Distribution {
  std::size_t count = 0;
  double min = 0, max = 0, mean = 0;
  double p01 = 0, p05 = 0, p50 = 0, p95 = 0, p99 = 0;  // percentiles
  double histogram_low = 0, histogram_high = 1;         // the histogram's range
  std::vector<std::size_t> histogram;                   // equal bins over it; values outside go to the end bins
};

struct QualityReport {
  ElementType type = ElementType::kHex8;
  std::size_t nodes = 0;
  std::size_t elements = 0;
  std::size_t elements_wall = 0, elements_lumen = 0;
  double volume = 0, volume_wall = 0, volume_lumen = 0;  // mm^3, signed element volumes summed
  std::size_t inverted = 0;    // elements of zero or negative volume
  std::size_t components = 0;  // of elements connected through shared nodes
  std::size_t ties = 0;

  // Hexahedra.
  Distribution scaled_jacobian;               // [-1, 1]
  std::size_t scaled_jacobian_below_0_2 = 0;  // the smoothing limit of the hex mesher

  // Tetrahedra.
  Distribution radius_edge_ratio;     // histogram over [0, 4]
  Distribution min_dihedral_degrees;  // histogram over [0, 90]
  double fraction_radius_edge_at_most_2 = 0;
  double fraction_min_dihedral_at_least_10 = 0;
};

QualityReport measure_quality(const Mesh& mesh);

// The scaled Jacobian of one hexahedron of `mesh` (its eight node ids): the
// measure above, shared with the boundary smoother's guard so that what the
// smoother promises is what the report shows.
double hex_scaled_jacobian(const Mesh& mesh, std::span<const NodeId> element);

// The report as JSON text (what write_quality_report writes).
std::string quality_json(const QualityReport& report);

// Writes the JSON report and a PNG histogram (scaled Jacobian for hexahedra,
// minimum dihedral angle for tetrahedra) atomically; errors name the file.
Status write_quality_report(const QualityReport& report, const std::filesystem::path& json,
                            const std::filesystem::path& png);

}  // namespace wood3d::mesh
