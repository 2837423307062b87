// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/mesh_job.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "wood3d/base/file_util.h"
#include "wood3d/base/log.h"
#include "wood3d/mesh/components.h"
#include "wood3d/mesh/export.h"
#include "wood3d/mesh/hex_mesher.h"
#include "wood3d/mesh/octree_mesher.h"
#include "wood3d/mesh/quality.h"
#include "wood3d/mesh/resample.h"
#include "wood3d/mesh/smoothing.h"
#include "wood3d/mesh/surface.h"
#include "wood3d/mesh/tet_mesher.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::mesh {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// "# key: value" comment lines of a NRRD header: the pipeline's provenance.
std::vector<std::pair<std::string, std::string>> nrrd_comments(const fs::path& path) {
  std::vector<std::pair<std::string, std::string>> out;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  while (std::getline(in, line) && !line.empty() && line != "\r") {
    if (line.size() < 2 || line[0] != '#') continue;
    const auto colon = line.find(": ");
    if (colon == std::string::npos) continue;
    out.emplace_back(line.substr(2, colon - 2), line.substr(colon + 2));
  }
  return out;
}

double available_memory_bytes() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kib = 0;
  std::string unit;
  while (in >> key >> kib >> unit) {
    if (key == "MemAvailable:") return kib * 1024.0;
  }
  return 8.0 * (1ull << 30);
}

std::string gib(double bytes) {
  char b[32];
  if (bytes >= double(1ull << 30)) std::snprintf(b, sizeof b, "%.1f GiB", bytes / double(1ull << 30));
  else std::snprintf(b, sizeof b, "%.1f MiB", bytes / double(1ull << 20));
  return b;
}

struct Region {
  int x = 0, y = 0, w = 0, h = 0;
};

// The volume's slice z, cropped to the region, as 0/1 labels.
void crop_slice(const pipeline::Volume& v, int z, const Region& r, std::vector<std::uint8_t>& out) {
  out.resize(static_cast<std::size_t>(r.w) * static_cast<std::size_t>(r.h));
  const auto& s = v.slice(z);
  for (int y = 0; y < r.h; ++y) {
    const std::uint8_t* row = s.data() + static_cast<std::size_t>(r.y + y) * static_cast<std::size_t>(v.width()) + static_cast<std::size_t>(r.x);
    for (int x = 0; x < r.w; ++x) out[static_cast<std::size_t>(y) * static_cast<std::size_t>(r.w) + static_cast<std::size_t>(x)] = row[x] != 0 ? 1 : 0;
  }
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// The numbers that bound time and memory: NaN, negative or absurd values are
// refused before the volume is read.
Status check_limits(const MeshOptions& o) {
  if (!std::isfinite(o.max_memory_gib) || o.max_memory_gib < 0 || o.max_memory_gib > 1e6)
    return invalid_argument("--max-memory " + fmt(o.max_memory_gib) + ": expected GiB from 0 (3/4 of available) to 1e6");
  if (!std::isfinite(o.max_edge_um) || o.max_edge_um < 0)
    return invalid_argument("--max-edge " + fmt(o.max_edge_um) + ": expected a length in um, or 0 for no bound");
  if (o.max_edge_um > 0 && o.type != "tet") return invalid_argument("--max-edge: only for --type tet");
  for (long long v : o.wall_labels)
    if (v < -32768 || v > 65535) return invalid_argument("--label " + std::to_string(v) + ": expected values from -32768 to 65535");
  return Status::ok();
}

// The checked options: what the names in MeshOptions stand for.
struct Choices {
  mesh::Format format{};
  mesh::BinRule rule{};
};

Result<Choices> check_options(const MeshOptions& o) {
  if (o.type != "hex" && o.type != "tet" && o.type != "octree") {
    return invalid_argument("--type '" + o.type + "': expected hex, tet or octree");
  }
  WOOD3D_RETURN_IF_ERROR(check_limits(o));
  std::string format_name = o.format;
  if (format_name.empty()) {
    format_name = o.output.extension().string();
    if (!format_name.empty()) format_name.erase(0, 1);
  }
  Choices c;
  auto format = mesh::parse_format(format_name);
  if (!format.is_ok()) return format.status().with_context("--format");
  c.format = *format;
  if (o.refine < 1 || o.refine > 8) return invalid_argument("--refine " + std::to_string(o.refine) + ": expected 1 to 8");
  if (o.bin < 1 || o.bin > 64) return invalid_argument("--bin " + std::to_string(o.bin) + ": expected 1 to 64");
  if (o.subdivide < 0 || o.subdivide > 256) return invalid_argument("--subdivide " + std::to_string(o.subdivide) + ": expected 0 (auto) to 256");
  if (o.bin_rule == "preserve") c.rule = mesh::BinRule::kPreserve;
  else if (o.bin_rule == "majority") c.rule = mesh::BinRule::kMajority;
  else return invalid_argument("--bin-rule '" + o.bin_rule + "': expected preserve or majority");
  if (o.lumen && o.type == "octree") return invalid_argument("--lumen: the octree meshes the wall only (use --type hex or tet)");
  if (o.quadratic && o.type != "tet") return invalid_argument("--quadratic: only for --type tet");
  if (o.surface_level < -1 || o.surface_level > 15) {
    return invalid_argument("--surface-level " + std::to_string(o.surface_level) + ": expected -1 (no limit) to 15");
  }
  if (o.balance != "face" && o.balance != "full") return invalid_argument("--balance '" + o.balance + "': expected face or full");
  if (o.smooth < 0 || o.smooth > 10000) return invalid_argument("--smooth " + std::to_string(o.smooth) + ": expected 0 (off) to 10000 iterations");
  if (o.smooth > 0 && o.type != "hex") {
    return invalid_argument("--smooth: only the uniform hex mesh is smoothed (--type hex), not --type " + o.type);
  }
  if (!(o.smooth_min_jacobian > 0 && o.smooth_min_jacobian < 1)) {
    return invalid_argument("--smooth-min-jacobian " + fmt(o.smooth_min_jacobian) + ": expected a scaled Jacobian between 0 and 1");
  }
  if (fs::exists(o.output) && !o.force) return failed_precondition(o.output.string() + " exists: use --force to replace it");
  return c;
}

// One run of the command: the volume as read, the grid it is meshed on, and
// what the report collects on the way.
struct Job {
  Job(const MeshOptions& options, Choices c) : o(options), choice(c) {}
  const MeshOptions& o;
  Choices choice;
  double limit = 0;  // bytes
  std::optional<pipeline::Volume> read;  // the volume as read
  Region region;
  std::uint64_t solid = 0, voxels = 0;  // in the ROI, before binning
  mesh::VoxelSize fine{}, voxel{};      // the volume's voxel, the mesh's
  int subdivide = 1, n = 1;             // layers per section, elements per voxel edge
  int bx = 0, by = 0, bz = 0;           // the mesh's grid
  double fraction = 0, est_elements = 0, est_bytes = 0;
  bool streamed = false;  // hex .inp without smoothing: written layer by layer
  std::vector<std::uint8_t> slice;
  mesh::Provenance prov;
  mesh::ExportOptions export_options;
  mesh::BinCounts bin_counts;
  json report;
  MeshSummary s;
  std::optional<mesh::Mesh> whole;  // empty when streamed

  Status too_large(double bytes, const std::string& what) const {
    return Status(ErrorCode::kUnavailable,
                  "the " + o.type + " mesh of " + std::to_string(bx) + " x " + std::to_string(by) + " x " + std::to_string(bz) +
                      " voxels would need about " + gib(bytes) + " (" + what + "), more than the limit of " + gib(limit) +
                      ": bin the volume (--bin), mesh a smaller --roi" + (o.type == "hex" ? ", or write .inp, which is streamed" : ""));
  }
};

// The connection rule's counts, which every mesher reports alike.
template <class MesherReport>
void take_repair_counts(const MesherReport& r, MeshSummary& s) {
  s.components_before = r.components_before;
  s.components_after = r.components_after;
  s.repaired_voxels = r.repaired_voxels;
}

// The volume and its ROI; one pass over it counts its solid voxels and its
// components (26-connected), so that the report says what binning did.
Status read_input(Job& j) {
  const MeshOptions& o = j.o;
  pipeline::NrrdInfo info;
  // The volume itself counts against the limit: its sizes are checked before it is read.
  auto volume = pipeline::read_nrrd(o.volume, {static_cast<std::uint64_t>(j.limit), o.wall_labels}, &info);
  if (!volume.is_ok()) return volume.status();
  if (o.wall_labels.empty() && info.distinct_values > 2) {
    std::string shown;
    for (long long x : info.values) shown += (shown.empty() ? "" : ", ") + std::to_string(x);
    log_warning("mesh", o.volume.string() + ": " + std::to_string(info.distinct_values) + " distinct values (" + shown +
                            (info.distinct_values > info.values.size() ? ", ..." : "") +
                            "); every nonzero one is meshed as wall: say which are with --label");
  }
  j.read = std::move(*volume);
  const pipeline::Volume& v = *j.read;
  j.region = Region{0, 0, v.width(), v.height()};
  if (o.roi) {
    const pipeline::Roi* roi = &*o.roi;
    if (roi->x < 0 || roi->y < 0 || roi->width <= 0 || roi->height <= 0 || roi->x + roi->width > v.width() ||
        roi->y + roi->height > v.height()) {
      return invalid_argument("--roi " + std::to_string(roi->x) + "," + std::to_string(roi->y) + "," + std::to_string(roi->width) +
                              "," + std::to_string(roi->height) + ": outside the volume (" + std::to_string(v.width()) + " x " +
                              std::to_string(v.height()) + " voxels)");
    }
    j.region = Region{roi->x, roi->y, roi->width, roi->height};
  }
  mesh::ComponentCounter input_components(j.region.w, j.region.h, 26);
  for (int z = 0; z < v.depth(); ++z) {
    crop_slice(v, z, j.region, j.slice);
    j.solid += static_cast<std::uint64_t>(std::count(j.slice.begin(), j.slice.end(), std::uint8_t{1}));
    input_components.push_layer(j.slice);
  }
  j.s.components_input = input_components.count();
  j.voxels = static_cast<std::uint64_t>(j.region.w) * static_cast<std::uint64_t>(j.region.h) * static_cast<std::uint64_t>(v.depth());
  if (j.solid == 0) return invalid_argument(o.volume.string() + ": the volume (in the ROI) has no solid voxel: nothing to mesh");
  if (j.solid == j.voxels) {
    return invalid_argument(o.volume.string() + ": the volume (in the ROI) is solid everywhere: no lumen was segmented; check the threshold");
  }
  return Status::ok();
}

// The mesh's grid and voxel, and the memory it needs: refused before anything is allocated.
Status plan_grid(Job& j) {
  const MeshOptions& o = j.o;
  const pipeline::Volume& v = *j.read;
  j.fine = mesh::VoxelSize{v.spacing().x_um, v.spacing().y_um, v.spacing().z_um};
  if (Status s = mesh::check_voxel_size(j.fine); !s) return s.with_context(o.volume.string());
  const double binned_x = j.fine.x_um * o.bin;
  j.subdivide = o.subdivide > 0 ? o.subdivide : std::max(1, static_cast<int>(std::lround(j.fine.z_um / binned_x)));
  j.n = o.refine;
  const int n = j.n;
  j.voxel = mesh::VoxelSize{j.fine.x_um * o.bin / n, j.fine.y_um * o.bin / n, j.fine.z_um / j.subdivide / n};
  const double smallest = std::min({j.voxel.x_um, j.voxel.y_um, j.voxel.z_um});
  if (o.max_edge_um > 0 && o.max_edge_um < 0.25 * smallest)
    return invalid_argument("--max-edge " + fmt(o.max_edge_um) + ": expected at least a quarter of the smallest voxel edge (" +
                            fmt(0.25 * smallest) + " um), or 0 for no bound");
  j.bx = (j.region.w + o.bin - 1) / o.bin * n;
  j.by = (j.region.h + o.bin - 1) / o.bin * n;
  j.bz = v.depth() * j.subdivide * n;
  const double bx = j.bx, by = j.by, bz = j.bz;
  j.fraction = static_cast<double>(j.solid) / static_cast<double>(j.voxels);
  j.est_elements = j.fraction * bx * by * bz * (o.lumen ? 1.0 / j.fraction : 1.0);
  // Smoothing moves nodes of layers already written: the mesh must be whole.
  j.streamed = o.type == "hex" && j.choice.format == mesh::Format::kInp && o.smooth == 0;
  if (o.type == "hex") {
    // The smoother's faces, rows and positions: about 400 B per element more.
    j.est_bytes = j.streamed ? 64.0 * (bx + 1.0) * (by + 1.0) : j.est_elements * (o.smooth > 0 ? 510.0 : 110.0);
  } else if (o.type == "octree") {
    j.est_bytes = 2.0 * bx * by * bz + j.est_elements * 110.0;
  } else {
    // The grid itself; TetGen's share is estimated from the boundary once
    // the grid is binned (mesh_tet).
    j.est_bytes = 3.0 * bx * by * bz;
  }
  if (j.est_bytes > j.limit) return j.too_large(j.est_bytes, "about " + fmt(j.est_elements) + " solid voxels");
  return Status::ok();
}

void add_provenance(Job& j) {
  const MeshOptions& o = j.o;
  mesh::Provenance& prov = j.prov;
  prov.add("source", fs::absolute(o.volume).string());
  for (auto& [k, val] : nrrd_comments(o.volume)) prov.add("volume." + k, val);
  prov.add("units", "length mm; modulus MPa; force N");
  prov.add("input_spacing_um", fmt(j.fine.x_um) + "," + fmt(j.fine.y_um) + "," + fmt(j.fine.z_um));
  prov.add("roi_voxels", std::to_string(j.region.x) + "," + std::to_string(j.region.y) + "," + std::to_string(j.region.w) + "," +
                             std::to_string(j.region.h));
  prov.add("bin", std::to_string(o.bin) + " (" + o.bin_rule + ")");
  prov.add("subdivide", std::to_string(j.subdivide));
  if (j.n > 1) prov.add("refine", std::to_string(j.n) + " (elements per voxel edge)");
  prov.add("voxel_um", fmt(j.voxel.x_um) + "," + fmt(j.voxel.y_um) + "," + fmt(j.voxel.z_um));
  prov.add("mesher", o.type);
  prov.add("connection_rule", "connect (edge/corner contacts filled, docs/meshes.md)");
}

json smoothing_json(const mesh::SmoothingOptions& so, const mesh::SmoothingReport& sr) {
  return {{"iterations", sr.iterations},
          {"lambda", so.lambda},
          {"mu", so.mu},
          {"min_jacobian_limit", so.min_scaled_jacobian},
          {"surface_nodes", sr.surface_nodes},
          {"box_nodes", sr.box_nodes},
          {"pinned_nodes", sr.pinned_nodes},
          {"moved_nodes", sr.moved_nodes},
          {"moves_rejected", sr.moves_rejected},
          {"moves_undone", sr.moves_undone},
          {"max_offset_mm", sr.max_offset_mm},
          {"min_scaled_jacobian_before", sr.min_scaled_jacobian_before},
          {"min_scaled_jacobian_after", sr.min_scaled_jacobian_after},
          {"wall_volume_before_mm3", sr.wall_volume_before_mm3},
          {"wall_volume_after_mm3", sr.wall_volume_after_mm3},
          {"wall_volume_change", sr.wall_volume_after_mm3 / sr.wall_volume_before_mm3 - 1.0},
          {"volume_before_mm3", sr.volume_before_mm3},
          {"volume_after_mm3", sr.volume_after_mm3}};
}

// Taubin smoothing of the whole hex mesh's boundary.
Status smooth_hex(Job& j) {
  mesh::SmoothingOptions so;
  so.iterations = j.o.smooth;
  so.min_scaled_jacobian = j.o.smooth_min_jacobian;
  // The ROI's box in the mesher's coordinates: its faces are the cuts
  // that stay planar, also where the solid does not reach them.
  so.box = std::array<mesh::Point3, 2>{mesh::Point3{0, 0, 0},
                                       mesh::Point3{j.bx * (j.voxel.x_um / 1000.0), j.by * (j.voxel.y_um / 1000.0),
                                                    static_cast<double>(j.bz) * j.voxel.z_um / 1000.0}};
  auto sr = mesh::smooth_boundary(*j.whole, so);
  if (!sr.is_ok()) return sr.status().with_context("--smooth");
  j.s.mesh_volume_mm3 = sr->wall_volume_after_mm3;
  j.whole->provenance.add("smoothing", "Taubin lambda " + fmt(so.lambda) + " mu " + fmt(so.mu) + ", " + std::to_string(so.iterations) +
                                           " iterations, scaled Jacobian >= " + fmt(so.min_scaled_jacobian));
  j.report["smoothing"] = smoothing_json(so, *sr);
  return Status::ok();
}

// The uniform hex mesh, layer by layer: streamed into the .inp, or built whole.
Status mesh_hex(Job& j) {
  const MeshOptions& o = j.o;
  std::unique_ptr<mesh::MeshSink> sink;
  mesh::Mesh built;
  if (j.streamed) {
    auto stream = mesh::open_inp_stream(o.output, j.prov, j.export_options);
    if (!stream.is_ok()) return stream.status();
    sink = std::move(*stream);
  } else {
    sink = std::make_unique<mesh::MeshBuilder>(built);
  }
  const int n = j.n;
  mesh::StreamingHexPipeline pipe(j.bx, j.by, j.voxel, mesh::HexOptions{.with_lumen = o.lumen}, *sink);
  for (int z = 0; z < j.read->depth(); ++z) {
    crop_slice(*j.read, z, j.region, j.slice);
    const auto binned = mesh::bin_slice(j.slice, j.region.w, j.region.h, o.bin, j.choice.rule, j.bin_counts);
    const auto refined = n > 1 ? mesh::refine_slice(binned, j.bx / n, j.by / n, n) : std::vector<std::uint8_t>();
    const std::vector<std::uint8_t>& layer = n > 1 ? refined : binned;
    for (int k = 0; k < j.subdivide * n; ++k) {
      if (Status st = pipe.push_layer(layer); !st) return st;
    }
  }
  auto r = pipe.finish();
  if (!r.is_ok()) return r.status();
  MeshSummary& s = j.s;
  s.nodes = r->counts.nodes;
  s.elements = r->counts.wall_elements + r->counts.lumen_elements;
  take_repair_counts(*r, s);
  s.voxel_volume_mm3 = r->solid_volume_mm3;
  s.mesh_volume_mm3 = r->solid_volume_mm3;
  j.report["wall_elements"] = r->counts.wall_elements;
  j.report["lumen_elements"] = r->counts.lumen_elements;
  if (!j.streamed) {
    built.provenance = j.prov;
    built.orientation.enabled = o.orientation;
    j.whole = std::move(built);
  }
  if (o.smooth > 0) return smooth_hex(j);
  return Status::ok();
}

// The ROI binned (and refined) into a grid for the tet and octree meshers.
mesh::LabelGrid binned_grid(Job& j) {
  const pipeline::Volume& v = *j.read;
  mesh::LabelGrid fine_grid(j.region.w, j.region.h, v.depth(), j.fine);
  for (int z = 0; z < v.depth(); ++z) {
    crop_slice(v, z, j.region, j.slice);
    std::copy(j.slice.begin(), j.slice.end(), fine_grid.slice(z).begin());
  }
  return mesh::refine(mesh::resample(fine_grid, j.o.bin, j.subdivide, j.choice.rule, j.bin_counts), j.n);
}

Status mesh_tet(Job& j, mesh::LabelGrid& grid) {
  const MeshOptions& o = j.o;
  // TetGen makes about 5.5 tetrahedra per boundary face of a voxel
  // surface at -q1.4/12 and its peak is about 600 B per tetrahedron
  // (bench_mesh on spruce: docs/meshes.md); the mesh we keep is less.
  const double faces = static_cast<double>(mesh::boundary_face_count(grid));
  // The lumen (--lumen) fills the cells with about as many again.
  // --max-edge fills the solid with tetrahedra no larger than a regular
  // one of that edge (a^3 / (6 sqrt 2)): refused here, not in TetGen.
  const double solid_um3 =
      static_cast<double>(j.solid) * j.fine.x_um * j.fine.y_um * j.fine.z_um * (o.lumen ? 1.0 / j.fraction : 1.0);
  const double edge_tets = o.max_edge_um > 0 ? solid_um3 / (std::pow(o.max_edge_um, 3) / (6.0 * std::sqrt(2.0))) : 0.0;
  const double tet_bytes =
      std::max(faces * 5.5 * (o.max_edge_um > 0 ? 2.0 : 1.0), edge_tets) * (o.lumen ? 2.0 : 1.0) * 600.0 + j.est_bytes;
  if (tet_bytes > j.limit) return j.too_large(tet_bytes, fmt(faces) + " boundary faces");
  mesh::TetOptions to;
  to.quadratic = o.quadratic;
  to.with_lumen = o.lumen;
  to.max_edge_um = o.max_edge_um;
  to.isolate = o.isolate_tetgen;
  to.memory_limit_bytes = static_cast<std::size_t>(j.limit);
  mesh::TetReport tr;
  auto m = mesh::tet_mesh(grid, to, &tr);
  if (!m.is_ok()) return m.status();
  j.whole = std::move(*m);
  take_repair_counts(tr, j.s);
  j.s.voxel_volume_mm3 = tr.voxel_volume_mm3;
  j.s.mesh_volume_mm3 = tr.mesh_volume_mm3;
  j.report["tetgen_switches"] = tr.switches;
  j.report["boundary_quads"] = tr.boundary_quads;
  if (o.lumen) {
    const auto lumen = static_cast<std::size_t>(std::count(j.whole->materials.begin(), j.whole->materials.end(), mesh::Material::kLumen));
    j.report["wall_elements"] = j.whole->element_count() - lumen;
    j.report["lumen_elements"] = lumen;
    j.report["lumen_volume_mm3"] = tr.lumen_volume_mm3;
  }
  return Status::ok();
}

Status mesh_octree(Job& j, mesh::LabelGrid& grid) {
  const MeshOptions& o = j.o;
  mesh::OctreeReport orp;
  const mesh::OctreeOptions octree{.max_level = o.max_level,
                                   .surface_level = o.surface_level < 0 ? 15 : o.surface_level,
                                   .balance = o.balance == "full" ? mesh::OctreeBalance::kFull : mesh::OctreeBalance::kFace};
  auto m = mesh::octree_mesh(grid, octree, &orp);
  if (!m.is_ok()) return m.status();
  j.whole = std::move(*m);
  take_repair_counts(orp, j.s);
  j.s.voxel_volume_mm3 = static_cast<double>(orp.uniform_elements) * j.voxel.x_um * j.voxel.y_um * j.voxel.z_um * 1e-9;
  j.s.mesh_volume_mm3 = mesh::mesh_volume(*j.whole);
  j.report["uniform_hex_elements"] = orp.uniform_elements;
  j.report["hanging_nodes"] = orp.hanging_nodes;
  json levels = json::array();
  for (int L = 0; L <= o.max_level; ++L) levels.push_back(orp.leaves_per_level[L]);
  j.report["leaves_per_level"] = levels;
  j.report["balance"] = o.balance;
  j.report["surface_level"] = o.surface_level;
  j.report["grid_offset_voxels"] = json::array({orp.offset[0], orp.offset[1], orp.offset[2]});
  return Status::ok();
}

// The tet or octree mesh, built whole from the binned grid.
Status mesh_whole(Job& j) {
  mesh::LabelGrid grid = binned_grid(j);
  WOOD3D_RETURN_IF_ERROR(j.o.type == "tet" ? mesh_tet(j, grid) : mesh_octree(j, grid));
  j.s.nodes = j.whole->nodes.size();
  j.s.elements = j.whole->element_count();
  j.whole->provenance = j.prov;
  j.whole->orientation.enabled = j.o.orientation;
  return Status::ok();
}

// The mesh file (unless it was streamed), its quality report, and the run's report.
Status write_outputs(Job& j, std::chrono::steady_clock::time_point t0) {
  const MeshOptions& o = j.o;
  MeshSummary& s = j.s;
  json& report = j.report;
  fs::path quality_json = o.output, quality_png = o.output;
  quality_json += ".quality.json";
  quality_png += ".quality.png";
  if (j.whole) {
    j.whole->provenance.add("elements", std::to_string(s.elements));
    j.whole->provenance.add("components", std::to_string(s.components_after));
    if (Status st = mesh::write_mesh(*j.whole, j.choice.format, o.output, j.export_options); !st) return st;
    const mesh::QualityReport q = mesh::measure_quality(*j.whole);
    if (Status st = mesh::write_quality_report(q, quality_json, quality_png); !st) return st;
    report["quality"] = json::parse(mesh::quality_json(q));
    report["quality_files"] = {quality_json.string(), quality_png.string()};
  } else {
    // The streamed hex mesh is never whole in memory: its elements are the
    // grid's axis-aligned boxes, so every scaled Jacobian is 1 by construction.
    report["quality"] = {{"scaled_jacobian", "1 for every element (axis-aligned voxel boxes; streamed, not measured)"}};
  }
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  report["nodes"] = s.nodes;
  report["elements"] = s.elements;
  report["components_input"] = s.components_input;  // before binning
  report["input_solid_volume_mm3"] = static_cast<double>(j.solid) * j.fine.x_um * j.fine.y_um * j.fine.z_um * 1e-9;
  report["components_before"] = s.components_before;  // after binning, before the connection rule
  report["components_after"] = s.components_after;
  report["repaired_voxels"] = s.repaired_voxels;
  report["binning_changed_voxels"] = j.bin_counts.changed_voxels;
  report["binning_kept_thin_walls"] = j.bin_counts.kept_by_span;
  report["voxel_volume_mm3"] = s.voxel_volume_mm3;
  report["mesh_volume_mm3"] = s.mesh_volume_mm3;
  report["seconds"] = s.seconds;
  s.report = o.output;
  s.report += ".report.json";
  return write_file_atomically(s.report, report.dump(2) + "\n");
}

}  // namespace

Status run_mesh(const MeshOptions& o, MeshSummary* summary) {
  const auto t0 = std::chrono::steady_clock::now();
  Result<Choices> choice = check_options(o);
  if (!choice.is_ok()) return choice.status();
  Job j(o, *choice);
  j.limit = o.max_memory_gib > 0 ? o.max_memory_gib * double(1ull << 30) : 0.75 * available_memory_bytes();
  WOOD3D_RETURN_IF_ERROR(read_input(j));
  WOOD3D_RETURN_IF_ERROR(plan_grid(j));
  add_provenance(j);
  j.export_options.incompatible_modes = o.incompatible_modes;
  j.report["type"] = o.type;
  j.report["format"] = mesh::format_name(j.choice.format);
  j.report["volume"] = o.volume.string();
  j.report["grid"] = {j.bx, j.by, j.bz};
  j.report["voxel_um"] = {j.voxel.x_um, j.voxel.y_um, j.voxel.z_um};
  j.s.type = o.type;
  WOOD3D_RETURN_IF_ERROR(o.type == "hex" ? mesh_hex(j) : mesh_whole(j));
  WOOD3D_RETURN_IF_ERROR(write_outputs(j, t0));
  if (summary != nullptr) *summary = j.s;
  return Status::ok();
}


}  // namespace wood3d::mesh
