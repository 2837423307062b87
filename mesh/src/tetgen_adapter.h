// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The one place that calls TetGen. Debian's libtet is built with
// TETLIBRARY, so TetGen reports failures by throwing an int (its error
// code); they stop here and become a Status that says what the code means.

#include <cstdint>
#include <string>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/mesh/surface.h"

namespace wood3d::mesh::detail {

struct TetgenResult {
  std::vector<Point3> points;        // µm
  std::vector<std::int32_t> tets;    // 4 per tetrahedron, 0-based
  std::vector<std::int32_t> regions; // per tetrahedron, its region's attribute (with region seeds)
};

// `switches` as on TetGen's command line without the dash (e.g. "pq1.4/12Q");
// with region seeds in `surface`, "A" is added and each tetrahedron carries
// its region's attribute, the seed's material number.
Result<TetgenResult> run_tetgen(const BoundarySurface& surface, const std::string& switches);

}  // namespace wood3d::mesh::detail
