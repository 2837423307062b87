// SPDX-License-Identifier: AGPL-3.0-or-later
// ANSYS .cdb in the blocked format ANSYS itself writes: element types,
// NBLOCK (3i9,6e21.13e3) and EBLOCK in the solid format (19i9), then the
// hanging-node ties as CE commands. Read with /PREP7 and CDREAD or /INPUT.

#include <algorithm>
#include <cmath>

#include "export_internal.h"
#include "wood3d/base/file_util.h"

namespace wood3d::mesh::detail {
namespace {

constexpr std::int64_t kMaxId = 999'999'999;  // what fits in i9

// The element type number (ET,n) and ANSYS element of each of ours. Linear
// tetrahedra are the degenerate tetrahedral form of SOLID185 (nodes I J K K
// L L L L), which keeps UX/UY/UZ as the only degrees of freedom like the
// other two; SOLID285 would add a pressure degree of freedom per node.
int ansys_type_number(ElementType t) { return t == ElementType::kTet10 ? 2 : 1; }
int ansys_element(ElementType t) { return t == ElementType::kTet10 ? 187 : 185; }

// The comment lines and /PREP7.
void put_header(TextBuffer& b, const Mesh& mesh) {
  b.put("! wood3d mesh, ANSYS blocked format (NBLOCK/EBLOCK)\n");
  b.put("! units: length mm, stress MPa, force N\n");
  for (const auto& [key, value] : mesh.provenance.fields) {
    b.put("! ");
    b.put(one_line(key));
    b.put(": ");
    b.put(one_line(value));
    b.put('\n');
  }
  b.put("/PREP7\n");
}

// Element coordinate system 11: x = R, y = T, z = L. LOCAL takes the
// rotations about z, then the new x, then the new y (THXY, THYZ, THZX);
// for the matrix with columns R, T, L = Rz(a) Rx(b) Ry(c) they are
// a = atan2(-T_x, T_y), b = asin(T_z), c = atan2(-R_z, L_z).
void put_orientation(TextBuffer& b, const Mesh& mesh) {
  const Point3& r = mesh.orientation.radial;
  const Point3& t = mesh.orientation.tangential;
  const Point3 l{r[1] * t[2] - r[2] * t[1], r[2] * t[0] - r[0] * t[2], r[0] * t[1] - r[1] * t[0]};
  auto degrees = [](double radians) { return radians * (180.0 / 3.14159265358979323846) + 0.0; };  // no "-0"
  b.put("! material orientation for orthotropic wood: element system 11, x = R, y = T, z = L (along the stack)\n");
  b.put("LOCAL,11,0,0,0,0,");
  b.put_double(degrees(std::atan2(-t[0], t[1])));
  b.put(',');
  b.put_double(degrees(std::asin(std::clamp(t[2], -1.0, 1.0))));
  b.put(',');
  b.put_double(degrees(std::atan2(-r[2], l[2])));
  b.put("\nCSYS,0\n");
}

void put_nblock(TextBuffer& b, const Mesh& mesh) {
  const auto node_count = static_cast<std::int64_t>(mesh.nodes.size());
  b.put("NBLOCK,6,SOLID,");
  b.put_int_width(node_count, 9);
  b.put(',');
  b.put_int_width(node_count, 9);
  b.put("\n(3i9,6e21.13e3)\n");
  for (std::int64_t i = 0; i < node_count; ++i) {
    const Point3& p = mesh.nodes[static_cast<std::size_t>(i)];
    b.put_int_width(i + 1, 9);
    b.put_int_width(0, 9);
    b.put_int_width(0, 9);
    b.put_e21_13e3(p[0]);
    b.put_e21_13e3(p[1]);
    b.put_e21_13e3(p[2]);
    b.put('\n');
  }
  b.put("N,R5.3,LOC,       -1,\n");
}

// Solid format: material, type, real, section, esys, birth/death, solid
// model ref, shape, node count, (unused), element id, then at most 8
// nodes on the first line and the rest on a second.
void put_eblock(TextBuffer& b, const Mesh& mesh) {
  const auto element_count = static_cast<std::int64_t>(mesh.element_count());
  const ElementType type = mesh.type;
  b.put("EBLOCK,19,SOLID,");
  b.put_int_width(element_count, 9);
  b.put(',');
  b.put_int_width(element_count, 9);
  b.put("\n(19i9)\n");
  const std::size_t n = static_cast<std::size_t>(nodes_per_element(type));
  NodeId nodes[10];
  for (std::int64_t e = 0; e < element_count; ++e) {
    const auto el = mesh.element(static_cast<std::size_t>(e));
    std::size_t count = n;
    if (type == ElementType::kTet4) {
      const NodeId degenerate[8] = {el[0], el[1], el[2], el[2], el[3], el[3], el[3], el[3]};
      std::copy(degenerate, degenerate + 8, nodes);
      count = 8;
    } else {
      std::copy(el.begin(), el.end(), nodes);  // SOLID187's order is Abaqus's
    }
    const auto material = static_cast<int>(mesh.materials[static_cast<std::size_t>(e)]);
    const std::int64_t esys = mesh.orientation.enabled ? 11 : 0;
    const std::int64_t head[11] = {material, ansys_type_number(type), 1, material, esys, 0, 0, 0,
                                   static_cast<std::int64_t>(count), 0, e + 1};
    for (std::int64_t v : head) b.put_int_width(v, 9);
    for (std::size_t k = 0; k < count; ++k) {
      if (k == 8) b.put('\n');
      b.put_int_width(nodes[k], 9);
    }
    b.put('\n');
  }
  b.put("       -1\n");
}

// Ties: u_dep - sum w_i u_i = 0 for UX, UY and UZ; ANSYS eliminates the
// first degree of freedom of an equation, the dependent one. A CE
// command takes three terms; "HIGH" continues the last equation.
void put_ties(TextBuffer& b, const Mesh& mesh) {
  for (const NodeTie& tie : mesh.ties) {
    for (const char* dof : {"UX", "UY", "UZ"}) {
      b.put("CE,NEXT,0,");
      b.put_int(tie.dependent);
      b.put(',');
      b.put(dof);
      b.put(",1");
      int terms = 1;
      for (const auto& [id, w] : tie.independents) {
        if (w == 0.0) continue;
        if (terms == 3) {
          b.put("\nCE,HIGH,0");
          terms = 0;
        }
        b.put(',');
        b.put_int(id);
        b.put(',');
        b.put(dof);
        b.put(',');
        b.put_double(-w);
        ++terms;
      }
      b.put('\n');
    }
  }
}

}  // namespace

Status write_cdb(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions&) {
  const auto node_count = static_cast<std::int64_t>(mesh.nodes.size());
  const auto element_count = static_cast<std::int64_t>(mesh.element_count());
  if (node_count > kMaxId || element_count > kMaxId) {
    return invalid_argument(path.string() + ": more than 999999999 nodes or elements do not fit the cdb i9 fields");
  }
  TextBuffer b(static_cast<std::size_t>(node_count) * 100 + static_cast<std::size_t>(element_count) * 200 + 4096);
  put_header(b, mesh);
  if (mesh.orientation.enabled) put_orientation(b, mesh);
  const ElementType type = mesh.type;
  b.put("ET,");
  b.put_int(ansys_type_number(type));
  b.put(',');
  b.put_int(ansys_element(type));
  b.put('\n');
  put_nblock(b, mesh);
  put_eblock(b, mesh);
  put_ties(b, mesh);
  b.put("FINISH\n");
  return write_file_atomically(path, b.bytes());
}

}  // namespace wood3d::mesh::detail
