// SPDX-License-Identifier: AGPL-3.0-or-later
#include "tetgen_adapter.h"

#include <cmath>
#include <cstring>
#include <new>
#include <vector>

#define TETLIBRARY
#include <tetgen.h>

namespace wood3d::mesh::detail {

namespace {

// TetGen's own codes (tetgen.cxx, terminatetetgen).
std::string tetgen_error_text(int code) {
  switch (code) {
    case 1: return "out of memory";
    case 2: return "internal error (a TetGen bug)";
    case 3: return "the input surface intersects itself";
    case 4: return "a very small input feature size was detected (points too close)";
    case 5: return "two very close input facets were detected";
    case 10: return "an input error was detected";
    default: return "error code " + std::to_string(code);
  }
}

}  // namespace

Result<TetgenResult> run_tetgen(const BoundarySurface& surface, const std::string& switches) {
  try {
    // tetgenio owns every array it points to and frees them with delete[].
    tetgenio in;
    in.firstnumber = 0;
    in.numberofpoints = static_cast<int>(surface.points.size());
    in.pointlist = new REAL[surface.points.size() * 3];
    for (std::size_t i = 0; i < surface.points.size(); ++i) {
      for (std::size_t k = 0; k < 3; ++k) in.pointlist[3 * i + k] = surface.points[i][k];
    }
    in.numberoffacets = static_cast<int>(surface.quads.size());
    in.facetlist = new tetgenio::facet[surface.quads.size()];
    for (std::size_t f = 0; f < surface.quads.size(); ++f) {
      tetgenio::facet& facet = in.facetlist[f];
      tetgenio::init(&facet);
      facet.numberofpolygons = 1;
      facet.polygonlist = new tetgenio::polygon[1];
      tetgenio::init(&facet.polygonlist[0]);
      facet.polygonlist[0].numberofvertices = 4;
      facet.polygonlist[0].vertexlist = new int[4];
      for (std::size_t k = 0; k < 4; ++k) facet.polygonlist[0].vertexlist[k] = surface.quads[f][k];
    }
    in.numberofholes = static_cast<int>(surface.holes.size());
    if (!surface.holes.empty()) {
      in.holelist = new REAL[surface.holes.size() * 3];
      for (std::size_t i = 0; i < surface.holes.size(); ++i) {
        for (std::size_t k = 0; k < 3; ++k) in.holelist[3 * i + k] = surface.holes[i][k];
      }
    }

    in.numberofregions = static_cast<int>(surface.regions.size());
    if (!surface.regions.empty()) {
      // x, y, z, attribute, volume bound (-1: none of its own).
      in.regionlist = new REAL[surface.regions.size() * 5];
      for (std::size_t i = 0; i < surface.regions.size(); ++i) {
        for (std::size_t k = 0; k < 3; ++k) in.regionlist[5 * i + k] = surface.regions[i].point[k];
        in.regionlist[5 * i + 3] = static_cast<REAL>(static_cast<int>(surface.regions[i].material));
        in.regionlist[5 * i + 4] = -1.0;
      }
    }

    tetgenio out;
    tetgenbehavior behaviour;
    const std::string all = surface.regions.empty() ? switches : switches + "A";
    std::vector<char> sw(all.begin(), all.end());
    sw.push_back('\0');
    if (!behaviour.parse_commandline(sw.data())) return invalid_argument("TetGen rejected the switches '" + switches + "'");
    tetrahedralize(&behaviour, &in, &out);

    TetgenResult result;
    result.points.resize(static_cast<std::size_t>(out.numberofpoints));
    for (std::size_t i = 0; i < result.points.size(); ++i) {
      for (std::size_t k = 0; k < 3; ++k) result.points[i][k] = out.pointlist[3 * i + k];
    }
    if (out.numberofcorners != 4) return internal_error("TetGen returned " + std::to_string(out.numberofcorners) + "-node tetrahedra");
    result.tets.assign(out.tetrahedronlist, out.tetrahedronlist + 4 * static_cast<std::size_t>(out.numberoftetrahedra));
    for (auto& id : result.tets) id -= out.firstnumber;
    if (!surface.regions.empty()) {
      if (out.numberoftetrahedronattributes < 1 || out.tetrahedronattributelist == nullptr) {
        return internal_error("TetGen returned no region attributes");
      }
      result.regions.resize(static_cast<std::size_t>(out.numberoftetrahedra));
      const auto stride = static_cast<std::size_t>(out.numberoftetrahedronattributes);
      for (std::size_t t = 0; t < result.regions.size(); ++t) {
        result.regions[t] = static_cast<std::int32_t>(std::lround(out.tetrahedronattributelist[t * stride]));
      }
    }
    return result;
  } catch (int code) {
    return Status(ErrorCode::kInternal, "TetGen failed: " + tetgen_error_text(code));
  } catch (const std::bad_alloc&) {
    return Status(ErrorCode::kUnavailable, "TetGen ran out of memory");
  }
}

}  // namespace wood3d::mesh::detail
