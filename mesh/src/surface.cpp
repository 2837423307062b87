// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/surface.h"

#include <algorithm>
#include <unordered_map>

namespace wood3d::mesh {

namespace {

// Components of the voxels labelled `label` != 0 (solid) or == 0 (void),
// 6-connected inside the box: one voxel each.
std::vector<std::array<int, 3>> component_seeds(const LabelGrid& g, bool solid) {
  auto in_phase = [&](std::size_t i) { return (g.labels[i] != 0) == solid; };
  std::vector<std::uint8_t> seen(g.labels.size(), 0);
  std::vector<std::array<int, 3>> seeds;
  std::vector<std::array<int, 3>> stack;
  for (int z = 0; z < g.nz; ++z) {
    for (int y = 0; y < g.ny; ++y) {
      for (int x = 0; x < g.nx; ++x) {
        const auto i = g.index(x, y, z);
        if (!in_phase(i) || seen[i] != 0) continue;
        seeds.push_back({x, y, z});
        seen[i] = 1;
        stack.push_back({x, y, z});
        while (!stack.empty()) {
          const auto p = stack.back();
          stack.pop_back();
          const int d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
          for (const auto& o : d) {
            const int qx = p[0] + o[0], qy = p[1] + o[1], qz = p[2] + o[2];
            if (qx < 0 || qy < 0 || qz < 0 || qx >= g.nx || qy >= g.ny || qz >= g.nz) continue;
            const auto j = g.index(qx, qy, qz);
            if (in_phase(j) && seen[j] == 0) { seen[j] = 1; stack.push_back({qx, qy, qz}); }
          }
        }
      }
    }
  }
  return seeds;
}

Point3 centre(const LabelGrid& g, const std::array<int, 3>& v) {
  return {(v[0] + 0.5) * g.voxel.x_um, (v[1] + 0.5) * g.voxel.y_um, (v[2] + 0.5) * g.voxel.z_um};
}

// Quadrilaterals on the voxel grid's faces, sharing their corner points.
class FaceWriter {
 public:
  FaceWriter(const LabelGrid& g, BoundarySurface& s)
      : g_(g), s_(s), px_(static_cast<std::int64_t>(g.nx) + 1), py_(static_cast<std::int64_t>(g.ny) + 1) {}

  enum Side { kLowX, kHighX, kLowY, kHighY, kLowZ, kHighZ };
  // The face of voxel (x, y, z) on `side`, corners ordered outward from the
  // voxel (right-handed).
  void face(int x, int y, int z, Side side) {
    switch (side) {
      case kLowX: s_.quads.push_back({point(x, y, z), point(x, y, z + 1), point(x, y + 1, z + 1), point(x, y + 1, z)}); break;
      case kHighX: s_.quads.push_back({point(x + 1, y, z), point(x + 1, y + 1, z), point(x + 1, y + 1, z + 1), point(x + 1, y, z + 1)}); break;
      case kLowY: s_.quads.push_back({point(x, y, z), point(x + 1, y, z), point(x + 1, y, z + 1), point(x, y, z + 1)}); break;
      case kHighY: s_.quads.push_back({point(x, y + 1, z), point(x, y + 1, z + 1), point(x + 1, y + 1, z + 1), point(x + 1, y + 1, z)}); break;
      case kLowZ: s_.quads.push_back({point(x, y, z), point(x, y + 1, z), point(x + 1, y + 1, z), point(x + 1, y, z)}); break;
      case kHighZ: s_.quads.push_back({point(x, y, z + 1), point(x + 1, y, z + 1), point(x + 1, y + 1, z + 1), point(x, y + 1, z + 1)}); break;
    }
  }

 private:
  std::int32_t point(int x, int y, int z) {
    const std::int64_t key = (static_cast<std::int64_t>(z) * py_ + y) * px_ + x;
    auto [it, fresh] = index_.emplace(key, static_cast<std::int32_t>(s_.points.size()));
    if (fresh) s_.points.push_back({x * g_.voxel.x_um, y * g_.voxel.y_um, z * g_.voxel.z_um});
    return it->second;
  }

  const LabelGrid& g_;
  BoundarySurface& s_;
  std::int64_t px_, py_;
  std::unordered_map<std::int64_t, std::int32_t> index_;
};

}  // namespace

BoundarySurface voxel_boundary(const LabelGrid& g) {
  BoundarySurface s;
  FaceWriter w(g, s);
  for (int z = 0; z < g.nz; ++z) {
    for (int y = 0; y < g.ny; ++y) {
      for (int x = 0; x < g.nx; ++x) {
        if (g.at(x, y, z) == 0) continue;
        // Faces towards void neighbours (or the outside).
        if (g.get(x - 1, y, z) == 0) w.face(x, y, z, FaceWriter::kLowX);
        if (g.get(x + 1, y, z) == 0) w.face(x, y, z, FaceWriter::kHighX);
        if (g.get(x, y - 1, z) == 0) w.face(x, y, z, FaceWriter::kLowY);
        if (g.get(x, y + 1, z) == 0) w.face(x, y, z, FaceWriter::kHighY);
        if (g.get(x, y, z - 1) == 0) w.face(x, y, z, FaceWriter::kLowZ);
        if (g.get(x, y, z + 1) == 0) w.face(x, y, z, FaceWriter::kHighZ);
      }
    }
  }
  for (const auto& v : component_seeds(g, false)) s.holes.push_back(centre(g, v));
  return s;
}

BoundarySurface voxel_interfaces(const LabelGrid& g) {
  BoundarySurface s;
  FaceWriter w(g, s);
  // The face of voxel (x, y, z) on its low side along each axis where the
  // label changes or the box begins; the high side only at the box's end.
  auto differs = [&](int x, int y, int z, int qx, int qy, int qz) {
    if (qx < 0 || qy < 0 || qz < 0) return true;
    return (g.at(x, y, z) != 0) != (g.at(qx, qy, qz) != 0);
  };
  for (int z = 0; z < g.nz; ++z) {
    for (int y = 0; y < g.ny; ++y) {
      for (int x = 0; x < g.nx; ++x) {
        if (differs(x, y, z, x - 1, y, z)) w.face(x, y, z, FaceWriter::kLowX);
        if (x + 1 == g.nx) w.face(x, y, z, FaceWriter::kHighX);
        if (differs(x, y, z, x, y - 1, z)) w.face(x, y, z, FaceWriter::kLowY);
        if (y + 1 == g.ny) w.face(x, y, z, FaceWriter::kHighY);
        if (differs(x, y, z, x, y, z - 1)) w.face(x, y, z, FaceWriter::kLowZ);
        if (z + 1 == g.nz) w.face(x, y, z, FaceWriter::kHighZ);
      }
    }
  }
  for (const auto& v : component_seeds(g, true)) s.regions.push_back({centre(g, v), Material::kWall});
  for (const auto& v : component_seeds(g, false)) s.regions.push_back({centre(g, v), Material::kLumen});
  return s;
}

std::size_t boundary_face_count(const LabelGrid& g) {
  std::size_t faces = 0;
  for (int z = 0; z < g.nz; ++z) {
    for (int y = 0; y < g.ny; ++y) {
      for (int x = 0; x < g.nx; ++x) {
        if (g.at(x, y, z) == 0) continue;
        faces += (g.get(x - 1, y, z) == 0) + (g.get(x + 1, y, z) == 0) + (g.get(x, y - 1, z) == 0) +
                 (g.get(x, y + 1, z) == 0) + (g.get(x, y, z - 1) == 0) + (g.get(x, y, z + 1) == 0);
      }
    }
  }
  return faces;
}

std::size_t non_manifold_edges(const BoundarySurface& surface) {
  std::unordered_map<std::uint64_t, int> uses;
  for (const auto& q : surface.quads) {
    for (int k = 0; k < 4; ++k) {
      auto a = static_cast<std::uint64_t>(q[static_cast<std::size_t>(k)]);
      auto b = static_cast<std::uint64_t>(q[static_cast<std::size_t>((k + 1) % 4)]);
      if (a > b) std::swap(a, b);
      ++uses[(a << 32) | b];
    }
  }
  return static_cast<std::size_t>(std::count_if(uses.begin(), uses.end(), [](const auto& e) { return e.second != 2; }));
}

}  // namespace wood3d::mesh
