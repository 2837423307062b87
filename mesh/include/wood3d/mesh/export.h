// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Mesh files for the solvers and viewers wood3d serves: Abaqus/CalculiX
// .inp (flat: no parts or assemblies), ANSYS .cdb (NBLOCK/EBLOCK, SOLID185 /
// SOLID187), Gmsh .msh 4.1 (ASCII) and VTK .vtu (XML). Every file states its
// units (mm, and MPa/N for the solver) and carries the mesh's provenance as
// comments or field data. Nothing half-written is ever visible under the
// final name: files are written to a temporary beside it and renamed.

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "wood3d/base/status.h"
#include "wood3d/mesh/mesh.h"

namespace wood3d::mesh {

enum class Format : std::uint8_t { kInp, kCdb, kMsh, kVtu };
Result<Format> parse_format(std::string_view name);  // "inp", "cdb", "msh", "vtu"
const char* format_name(Format f);

// A vector per node (e.g. the displacement the analysis computed), written
// as point data where the format has it (.vtu only; the other writers
// ignore it). `values` holds one Point3 per node, in node order.
struct PointField {
  std::string name;
  std::vector<Point3> values;
};

struct ExportOptions {
  // Hexahedra as C3D8I (incompatible modes: no shear locking in bending)
  // instead of C3D8. Abaqus/CalculiX only.
  bool incompatible_modes = false;
  std::vector<PointField> point_fields;  // .vtu only
};

Status write_mesh(const Mesh& mesh, Format format, const std::filesystem::path& path,
                  const ExportOptions& options = {});

// A streaming .inp writer for meshers that never hold the whole mesh (the
// hex mesher): *NODE and *ELEMENT blocks as they come, element sets per
// material at the end. The file appears under `path` only at finish().
Result<std::unique_ptr<MeshSink>> open_inp_stream(const std::filesystem::path& path, const Provenance& provenance,
                                                  const ExportOptions& options = {});
// The side file the stream keeps its elements in until finish() joins them
// to `path` (staged too, so that a crash leaves only temporaries of both).
std::filesystem::path inp_stream_side_file(const std::filesystem::path& path);

}  // namespace wood3d::mesh
