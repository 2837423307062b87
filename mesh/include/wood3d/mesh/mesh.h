// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The finite element mesh every mesher produces and every exporter reads.
// Units are fixed so that a solver needs no guessing: coordinates in mm,
// moduli in MPa, forces in N. Node and element ids are 1-based and dense, in
// the order they were added (solvers and file formats number from 1).
//
// A mesh reaches an exporter either whole (`Mesh`, for tetrahedra, octrees
// and small hex meshes) or as a stream (`MeshSink`, for the hex mesher,
// which never holds more than one layer): `Mesh` is itself filled through
// the sink interface, so both paths write the same files.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "wood3d/base/status.h"

namespace wood3d::mesh {

using NodeId = std::int64_t;  // 1-based
using Point3 = std::array<double, 3>;  // mm

enum class ElementType : std::uint8_t {
  kHex8,   // C3D8 / SOLID185 / VTK_HEXAHEDRON; node order: bottom face counter-clockwise seen from +z, then top
  kTet4,   // C3D4 / SOLID185 (degenerate: SOLID285 would add a pressure dof) / VTK_TETRA
  kTet10,  // C3D10 / SOLID187 / VTK_QUADRATIC_TETRA; Abaqus order: 4 corners, then edges 12 23 31 14 24 34
};
int nodes_per_element(ElementType t);
const char* element_type_name(ElementType t);  // "hex8", "tet4", "tet10"

// Materials are small integers; names come with the mesh.
enum class Material : std::uint8_t { kWall = 1, kLumen = 2 };
const char* material_name(Material m);  // "WALL", "LUMEN"

// u(dependent) = sum of weight * u(independent), for every displacement
// component: how the octree ties a hanging node to the corners of the
// coarse edge or face it lies on. Written as *EQUATION (Abaqus/CalculiX) or
// CE (ANSYS); formats without constraints (msh, vtu) carry none.
struct NodeTie {
  NodeId dependent = 0;
  std::vector<std::pair<NodeId, double>> independents;
};

// Per-element material orientation for orthotropic wood: L along the stack
// (z), R and T in the section plane. One global orientation is enough for a
// straight block; it is written as *ORIENTATION when requested.
struct Orientation {
  bool enabled = false;
  Point3 radial{1, 0, 0};      // R
  Point3 tangential{0, 1, 0};  // T (L = R x T)
};

// Where the mesh came from, written as comments or field data by every
// exporter: spacing, ROI, thresholds, registration summary, mesher options.
struct Provenance {
  std::vector<std::pair<std::string, std::string>> fields;
  void add(std::string key, std::string value) { fields.emplace_back(std::move(key), std::move(value)); }
};

// Receives a mesh piece by piece. Nodes are numbered in arrival order from
// 1; elements may only name nodes that have already arrived. Every call
// returns a Status so that a full disk stops the mesher at once.
class MeshSink {
 public:
  virtual ~MeshSink() = default;
  virtual Status add_nodes(std::span<const Point3> points) = 0;
  // `connectivity` holds nodes_per_element(type) ids per element.
  virtual Status add_elements(ElementType type, Material material, std::span<const NodeId> connectivity) = 0;
  virtual Status add_ties(std::span<const NodeTie> ties) = 0;
  // After the last piece. Writers close (and atomically publish) their file here.
  virtual Status finish() = 0;
};

// A whole mesh in memory. Elements of one mesh share one type.
struct Mesh {
  ElementType type = ElementType::kHex8;
  std::vector<Point3> nodes;
  std::vector<NodeId> connectivity;   // nodes_per_element(type) per element
  std::vector<Material> materials;    // one per element
  std::vector<NodeTie> ties;
  Orientation orientation;
  Provenance provenance;

  std::size_t element_count() const { return materials.size(); }
  std::span<const NodeId> element(std::size_t e) const {
    const auto n = static_cast<std::size_t>(nodes_per_element(type));
    return {connectivity.data() + e * n, n};
  }
  const Point3& node(NodeId id) const { return nodes[static_cast<std::size_t>(id - 1)]; }
};

// A sink that fills a Mesh (the mesh must outlive the sink).
class MeshBuilder final : public MeshSink {
 public:
  explicit MeshBuilder(Mesh& mesh) : mesh_(mesh) {}
  Status add_nodes(std::span<const Point3> points) override;
  Status add_elements(ElementType type, Material material, std::span<const NodeId> connectivity) override;
  Status add_ties(std::span<const NodeTie> ties) override;
  Status finish() override { return Status::ok(); }

 private:
  Mesh& mesh_;
  bool has_elements_ = false;
};

// Replays a whole mesh into a sink (how a Mesh reaches a streaming writer).
Status replay(const Mesh& mesh, MeshSink& sink);

// Signed volume of the tetrahedron abcd: positive when d lies on the side
// of abc that a, b, c turn counter-clockwise about (Abaqus's order).
double tet_volume(const Point3& a, const Point3& b, const Point3& c, const Point3& d);

// Signed volume of one element in mm^3 (positive for correct node order).
double element_volume(const Mesh& mesh, std::size_t e);
// Connected pieces of a mesh: elements are joined when they share a node.
std::size_t element_components(const Mesh& mesh, const Material* material = nullptr);  // of one material, when given

// Sum of element volumes of one material, or of all when `material` is null.
double mesh_volume(const Mesh& mesh, const Material* material = nullptr);

}  // namespace wood3d::mesh
