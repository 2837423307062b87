// SPDX-License-Identifier: AGPL-3.0-or-later
// Helper of the exporter script test and the speed measurement:
//   mesh_export_tool fixtures DIR         every fixture in every format into DIR
//                                         (which must exist), plus
//                                         NAME.expected.json with the counts
//                                         and volume the readers must find
//   mesh_export_tool speed FILE NX NY NZ  streams an all-solid NX*NY*NZ hex
//                                         grid through open_inp_stream, layer
//                                         by layer, and prints elements/s

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "mesh_fixtures.h"
#include "wood3d/mesh/export.h"
#include "wood3d/mesh/quality.h"

namespace {

using namespace wood3d::mesh;

int fail(const wood3d::Status& s) {
  std::fprintf(stderr, "mesh_export_tool: %s\n", s.to_string().c_str());
  return 1;
}

void write_expected(const std::filesystem::path& path, const Mesh& m) {
  const Material wall = Material::kWall, lumen = Material::kLumen;
  std::ofstream out(path);
  out << "{\"type\": \"" << element_type_name(m.type) << "\", \"nodes\": " << m.nodes.size()
      << ", \"elements\": " << m.element_count() << ", \"ties\": " << m.ties.size() << ", \"volume\": "
      << mesh_volume(m) << ", \"volume_wall\": " << mesh_volume(m, &wall) << ", \"volume_lumen\": "
      << mesh_volume(m, &lumen) << ", \"orientation\": " << (m.orientation.enabled ? "true" : "false") << "}\n";
}

// An all-solid nx*ny*nz grid of cubes of side h, streamed one layer at a
// time: the nodes of the layer's top plane, then its elements, alternating
// WALL and LUMEN by layer so that the element sets have one range per layer.
wood3d::Status stream_grid(MeshSink& sink, int nx, int ny, int nz, double h, bool two_materials) {
  const auto plane = static_cast<std::size_t>(nx + 1) * static_cast<std::size_t>(ny + 1);
  std::vector<Point3> nodes(plane);
  std::vector<NodeId> conn(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) * 8);
  auto add_plane = [&](int k) {
    std::size_t n = 0;
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) nodes[n++] = {i * h, j * h, k * h};
    }
    return sink.add_nodes(nodes);
  };
  WOOD3D_RETURN_IF_ERROR(add_plane(0));
  for (int k = 0; k < nz; ++k) {
    WOOD3D_RETURN_IF_ERROR(add_plane(k + 1));
    const auto base = static_cast<NodeId>(plane) * k + 1;
    const auto row = static_cast<NodeId>(nx + 1);
    const auto up = static_cast<NodeId>(plane);
    std::size_t c = 0;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const NodeId n0 = base + j * row + i;
        const NodeId q[8] = {n0, n0 + 1, n0 + 1 + row, n0 + row, n0 + up, n0 + 1 + up, n0 + 1 + row + up, n0 + row + up};
        for (NodeId v : q) conn[c++] = v;
      }
    }
    const Material m = two_materials && k % 2 == 1 ? Material::kLumen : Material::kWall;
    WOOD3D_RETURN_IF_ERROR(sink.add_elements(ElementType::kHex8, m, conn));
  }
  return sink.finish();
}

int fixtures(const std::filesystem::path& dir) {
  for (const auto& f : wood3d::mesh::testing::all_fixtures()) {
    for (Format format : {Format::kInp, Format::kCdb, Format::kMsh, Format::kVtu}) {
      const auto path = dir / (f.name + "." + format_name(format));
      ExportOptions options;
      if (format == Format::kVtu) {
        // A displacement-like field with a known value at every node: 1 % of its position.
        PointField u{"displacement", {}};
        for (const Point3& p : f.mesh.nodes) u.values.push_back({0.01 * p[0], 0.01 * p[1], 0.01 * p[2]});
        options.point_fields.push_back(std::move(u));
      }
      if (wood3d::Status s = write_mesh(f.mesh, format, path, options); !s) return fail(s);
    }
    write_expected(dir / (f.name + ".expected.json"), f.mesh);
  }
  // C3D8I, and a streamed mesh with several *NODE / *ELEMENT blocks and
  // element sets of several ranges each.
  ExportOptions c3d8i;
  c3d8i.incompatible_modes = true;
  const Mesh block = wood3d::mesh::testing::hex_block();
  if (auto s = write_mesh(block, Format::kInp, dir / "hex_block_c3d8i.inp", c3d8i); !s) return fail(s);
  write_expected(dir / "hex_block_c3d8i.expected.json", block);

  Provenance p;
  p.add("fixture", "streamed 4 x 3 x 5 grid, materials alternating by layer");
  auto sink = open_inp_stream(dir / "streamed.inp", p);
  if (!sink) return fail(sink.status());
  if (auto s = stream_grid(**sink, 4, 3, 5, 0.25, true); !s) return fail(s);
  Mesh same;
  MeshBuilder builder(same);
  if (auto s = stream_grid(builder, 4, 3, 5, 0.25, true); !s) return fail(s);
  write_expected(dir / "streamed.expected.json", same);
  return 0;
}

int speed(const std::filesystem::path& path, int nx, int ny, int nz) {
  Provenance p;
  p.add("fixture", "speed measurement");
  const auto start = std::chrono::steady_clock::now();
  auto sink = open_inp_stream(path, p);
  if (!sink) return fail(sink.status());
  if (auto s = stream_grid(**sink, nx, ny, nz, 0.01, true); !s) return fail(s);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double elements = double(nx) * ny * nz;
  std::printf("%.0f hex elements, %.0f nodes, %.1f MB in %.2f s (generated, written, fsynced, renamed): "
              "%.2f million elements/s\n",
              elements, double(nx + 1) * (ny + 1) * (nz + 1), double(std::filesystem::file_size(path)) / 1e6,
              seconds, elements / seconds / 1e6);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  if (cmd == "fixtures" && argc == 3) return fixtures(argv[2]);
  if (cmd == "speed" && argc == 6) return speed(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), std::atoi(argv[5]));
  std::fprintf(stderr, "usage: mesh_export_tool fixtures DIR | speed FILE NX NY NZ\n");
  return 2;
}
