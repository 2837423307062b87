// SPDX-License-Identifier: AGPL-3.0-or-later
// VTK XML unstructured grid (.vtu), ASCII: VTK_HEXAHEDRON (12, never
// VTK_VOXEL, whose node order differs), VTK_TETRA (10) and
// VTK_QUADRATIC_TETRA (24, whose node order is Abaqus's). Cell data
// "material"; point data from ExportOptions::point_fields; field data
// "units" and one array per provenance entry, each a UTF-8 string stored as
// UInt8 character codes (what every reader of ASCII field data accepts).

#include <utility>

#include "export_internal.h"
#include "wood3d/base/file_util.h"

namespace wood3d::mesh::detail {
namespace {

int vtk_type(ElementType t) {
  switch (t) {
    case ElementType::kHex8: return 12;
    case ElementType::kTet4: return 10;
    case ElementType::kTet10: return 24;
  }
  return 0;
}

std::string xml_escaped(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\n':
      case '\r': out += ' '; break;
      default: out += c;
    }
  }
  return out;
}

void put_string_array(TextBuffer& b, std::string_view name, std::string_view value) {
  b.put("      <DataArray type=\"UInt8\" Name=\"");
  b.put(xml_escaped(name));
  b.put("\" NumberOfTuples=\"");
  b.put_int(static_cast<std::int64_t>(value.size()));
  b.put("\" format=\"ascii\">");
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (i > 0) b.put(' ');
    b.put_int(static_cast<unsigned char>(value[i]));
  }
  b.put("</DataArray>\n");
}

// The XML head with provenance as comments and as field data.
void put_head(TextBuffer& b, const Mesh& mesh) {
  b.put("<?xml version=\"1.0\"?>\n");
  b.put("<!-- wood3d mesh; units: length mm -->\n");
  for (const auto& [key, value] : mesh.provenance.fields) {
    std::string line = one_line(key) + ": " + one_line(value);
    // "--" may not appear inside an XML comment.
    for (std::size_t i = line.find("--"); i != std::string::npos; i = line.find("--", i)) line[i + 1] = '~';
    b.put("<!-- ");
    b.put(line);
    b.put(" -->\n");
  }
  b.put("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
  b.put("  <UnstructuredGrid>\n    <FieldData>\n");
  put_string_array(b, "units", "mm");
  for (const auto& [key, value] : mesh.provenance.fields) put_string_array(b, key, value);
  if (mesh.orientation.enabled) {  // material axes R and T (L = R x T, along the stack)
    for (const auto& [name, axis] : {std::pair{"orientation_radial", mesh.orientation.radial},
                                     std::pair{"orientation_tangential", mesh.orientation.tangential}}) {
      b.put("      <DataArray type=\"Float64\" Name=\"");
      b.put(name);
      b.put("\" NumberOfTuples=\"1\" NumberOfComponents=\"3\" format=\"ascii\">");
      b.put_doubles(axis, " ");
      b.put("</DataArray>\n");
    }
  }
  b.put("    </FieldData>\n");
}

void put_cells(TextBuffer& b, const Mesh& mesh) {
  const std::size_t element_count = mesh.element_count();
  const auto n = static_cast<std::size_t>(nodes_per_element(mesh.type));
  b.put("      <Cells>\n        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
  for (std::size_t e = 0; e < element_count; ++e) {
    const auto el = mesh.element(e);
    for (std::size_t k = 0; k < n; ++k) {
      if (k > 0) b.put(' ');
      b.put_int(el[k] - 1);  // VTK counts from 0
    }
    b.put('\n');
  }
  b.put("        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
  for (std::size_t e = 1; e <= element_count; ++e) {
    b.put_int(static_cast<std::int64_t>(e * n));
    b.put(e % 16 == 0 || e == element_count ? '\n' : ' ');
  }
  b.put("        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
  for (std::size_t e = 1; e <= element_count; ++e) {
    b.put_int(vtk_type(mesh.type));
    b.put(e % 32 == 0 || e == element_count ? '\n' : ' ');
  }
  b.put("        </DataArray>\n      </Cells>\n");
}

void put_point_fields(TextBuffer& b, const std::vector<PointField>& fields) {
  b.put("      <PointData Vectors=\"");
  b.put(xml_escaped(fields.front().name));
  b.put("\">\n");
  for (const PointField& f : fields) {
    b.put("        <DataArray type=\"Float64\" Name=\"");
    b.put(xml_escaped(f.name));
    b.put("\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for (const Point3& v : f.values) {
      b.put_doubles(v, " ");
      b.put('\n');
    }
    b.put("        </DataArray>\n");
  }
  b.put("      </PointData>\n");
}

}  // namespace

Status write_vtu(const Mesh& mesh, const std::filesystem::path& path, const ExportOptions& options) {
  const std::size_t node_count = mesh.nodes.size();
  const std::size_t element_count = mesh.element_count();
  const auto n = static_cast<std::size_t>(nodes_per_element(mesh.type));
  TextBuffer b(node_count * (80 + 70 * options.point_fields.size()) + element_count * (n * 10 + 16) + 4096);
  put_head(b, mesh);
  b.put("    <Piece NumberOfPoints=\"");
  b.put_int(static_cast<std::int64_t>(node_count));
  b.put("\" NumberOfCells=\"");
  b.put_int(static_cast<std::int64_t>(element_count));
  b.put("\">\n");

  b.put("      <Points>\n        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" "
        "format=\"ascii\">\n");
  for (const Point3& p : mesh.nodes) {
    b.put_coords(p, " ");
    b.put('\n');
  }
  b.put("        </DataArray>\n      </Points>\n");

  put_cells(b, mesh);
  b.put("      <CellData Scalars=\"material\">\n        <DataArray type=\"Int32\" Name=\"material\" "
        "format=\"ascii\">\n");
  for (std::size_t e = 1; e <= element_count; ++e) {
    b.put_int(static_cast<int>(mesh.materials[e - 1]));
    b.put(e % 32 == 0 || e == element_count ? '\n' : ' ');
  }
  b.put("        </DataArray>\n      </CellData>\n");

  if (!options.point_fields.empty()) put_point_fields(b, options.point_fields);
  b.put("    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
  return write_file_atomically(path, b.bytes());
}

}  // namespace wood3d::mesh::detail
