// SPDX-License-Identifier: AGPL-3.0-or-later
// The mesh targets of issue 4, measured (not a test: figures go to
// docs/meshes.md):
//   hex: a 512 x 512 x L volume (spruce, about 30 % solid) streamed through
//        the repair, the hex mesher and the .inp writer; elements per second
//        and the peak memory, for L = 50 and L = 200 (the peak must not grow
//        with L);
//   tet: TetGen on a 256 x 256 x 64 spruce ROI (0.47 x 0.47 x 15 µm, binned
//        4 and subdivided 8 to near-cubic voxels), with its quality figures;
//   octree: the same ROI binned 4 and binned 2, element count against the
//        uniform hex mesh at the same resolution, face- and fully balanced;
//   octree-fine: the same ROI at its own 0.47 µm pixel (134 M voxels).
// Usage: bench_mesh [hex|tet|octree|octree-fine|all] [output dir, default /tmp]
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "wood3d/mesh/export.h"
#include "wood3d/mesh/hex_mesher.h"
#include "wood3d/mesh/octree_mesher.h"
#include "wood3d/mesh/quality.h"
#include "wood3d/mesh/resample.h"
#include "wood3d/mesh/tet_mesher.h"
#include "wood3d/sim/truth_volume.h"

namespace {

using namespace wood3d;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Current and peak resident memory of this process, MiB (from /proc).
double rss_mib(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == field) {
      double kib = 0;
      in >> kib;
      return kib / 1024.0;
    }
    in.ignore(1 << 20, '\n');
  }
  return 0;
}

int bench_hex(const std::filesystem::path& dir) {
  // 16 distinct spruce sections at 1.88 µm (a 962 µm field binned from
  // 0.47 µm), cycled along the stack: the mesher sees real cell-wall
  // geometry, and sampling the specimen stays out of the timing.
  constexpr int kN = 512, kDistinct = 16;
  auto specimen = sim::make_specimen(sim::Species::kSpruce, 1);
  const auto grid = sim::centred_grid(kN, kN, kDistinct, 1.88, 1.88, 15);
  const std::vector<std::uint8_t> slices = sim::sample_labels(*specimen, grid);
  std::size_t solid = 0;
  for (auto v : slices) solid += v;
  std::printf("hex: 512 x 512 sections, solid fraction %.3f\n", static_cast<double>(solid) / static_cast<double>(slices.size()));
  for (int layers : {50, 200}) {
    const auto path = dir / ("bench_hex_" + std::to_string(layers) + ".inp");
    const double rss_before = rss_mib("VmRSS:");
    const auto t0 = Clock::now();
    auto sink = mesh::open_inp_stream(path, mesh::Provenance{});
    if (!sink.is_ok()) { std::fprintf(stderr, "%s\n", sink.status().to_string().c_str()); return 1; }
    mesh::StreamingHexPipeline pipe(kN, kN, mesh::VoxelSize{1.88, 1.88, 1.875}, {}, **sink);
    const std::size_t n = static_cast<std::size_t>(kN) * kN;
    for (int z = 0; z < layers; ++z) {
      std::span<const std::uint8_t> s(slices.data() + static_cast<std::size_t>(z % kDistinct) * n, n);
      if (Status st = pipe.push_layer(s); !st) { std::fprintf(stderr, "%s\n", st.to_string().c_str()); return 1; }
    }
    auto r = pipe.finish();
    const double t = seconds_since(t0);
    if (!r.is_ok()) { std::fprintf(stderr, "%s\n", r.status().to_string().c_str()); return 1; }
    const auto elements = r->counts.wall_elements;
    std::printf("hex %3d layers: %lu elements, %lu nodes, %.2f s = %.2f M elements/s, file %.0f MB, "
                "RSS before %.0f MiB, peak %.0f MiB, components %zu -> %zu, repaired %lu\n",
                layers, static_cast<unsigned long>(elements), static_cast<unsigned long>(r->counts.nodes), t,
                static_cast<double>(elements) / t / 1e6, static_cast<double>(std::filesystem::file_size(path)) / 1e6,
                rss_before, rss_mib("VmHWM:"), r->components_before, r->components_after,
                static_cast<unsigned long>(r->repaired_voxels));
    std::filesystem::remove(path);
  }
  return 0;
}

mesh::LabelGrid spruce_roi(int bin = 4, int subdivide = 8) {
  auto specimen = sim::make_specimen(sim::Species::kSpruce, 1);
  const auto g = sim::centred_grid(256, 256, 64, 0.47, 0.47, 15);
  mesh::LabelGrid fine(256, 256, 64, mesh::VoxelSize{0.47, 0.47, 15});
  fine.labels = sim::sample_labels(*specimen, g);
  mesh::BinCounts counts;
  mesh::LabelGrid grid = mesh::resample(fine, bin, subdivide, mesh::BinRule::kPreserve, counts);
  std::printf("ROI 256 x 256 x 64 at 0.47/15 µm, solid %.3f; binned %d, subdivided %d: %d x %d x %d at %.3f µm, "
              "binning changed %lu voxels (%.1f %%)\n",
              fine.solid_fraction(), bin, subdivide, grid.nx, grid.ny, grid.nz, grid.voxel.x_um, static_cast<unsigned long>(counts.changed_voxels),
              100.0 * static_cast<double>(counts.changed_voxels) / static_cast<double>(fine.labels.size()));
  return grid;
}

void print_distribution(const char* name, const mesh::Distribution& d) {
  std::printf("  %s: min %.3f p01 %.3f p05 %.3f median %.3f p95 %.3f p99 %.3f max %.3f\n", name, d.min, d.p01, d.p05, d.p50,
              d.p95, d.p99, d.max);
}

int bench_tet() {
  mesh::LabelGrid grid = spruce_roi();
  const auto t0 = Clock::now();
  mesh::TetReport r;
  auto m = mesh::tet_mesh(grid, mesh::TetOptions{}, &r);
  const double t = seconds_since(t0);
  if (!m.is_ok()) { std::fprintf(stderr, "%s\n", m.status().to_string().c_str()); return 1; }
  struct rusage children{};
  getrusage(RUSAGE_CHILDREN, &children);
  const mesh::QualityReport q = mesh::measure_quality(*m);
  std::printf("tet: %zu nodes, %zu tetrahedra from %zu boundary quads in %.1f s (TetGen child peak %.0f MiB), switches %s\n",
              m->nodes.size(), m->element_count(), r.boundary_quads, t, static_cast<double>(children.ru_maxrss) / 1024.0,
              r.switches.c_str());
  std::printf("  components %zu -> %zu, volume %.6g mm^3 vs voxels %.6g (%.4f %%), repaired %lu voxels\n", r.components_before,
              r.components_after, r.mesh_volume_mm3, r.voxel_volume_mm3,
              100.0 * (r.mesh_volume_mm3 - r.voxel_volume_mm3) / r.voxel_volume_mm3, static_cast<unsigned long>(r.repaired_voxels));
  std::printf("  radius-edge <= 2: %.4f %%, min dihedral >= 10 deg: %.4f %%\n", 100 * q.fraction_radius_edge_at_most_2,
              100 * q.fraction_min_dihedral_at_least_10);
  print_distribution("radius-edge", q.radius_edge_ratio);
  print_distribution("min dihedral", q.min_dihedral_degrees);
  return 0;
}

int bench_octree(int bin, int subdivide, mesh::OctreeBalance balance, int surface_level = 15) {
  mesh::LabelGrid grid = spruce_roi(bin, subdivide);
  const auto t0 = Clock::now();
  mesh::OctreeReport r;
  auto m = mesh::octree_mesh(grid, mesh::OctreeOptions{.surface_level = surface_level, .balance = balance}, &r);
  const double t = seconds_since(t0);
  if (!m.is_ok()) { std::fprintf(stderr, "%s\n", m.status().to_string().c_str()); return 1; }
  std::printf("octree (%s balance, surface level %d): %zu elements vs %lu uniform hexahedra (%.2fx fewer), %zu hanging nodes, components %zu -> %zu, %.1f s\n",
              balance == mesh::OctreeBalance::kFace ? "face" : "full", surface_level, m->element_count(),
              static_cast<unsigned long>(r.uniform_elements),
              static_cast<double>(r.uniform_elements) / static_cast<double>(m->element_count()), r.hanging_nodes,
              r.components_before, r.components_after, t);
  std::printf("  leaves per level:");
  for (int L = 0; L <= 4; ++L) std::printf(" %lu", static_cast<unsigned long>(r.leaves_per_level[L]));
  std::printf("; grid offset %d %d %d voxels\n", r.offset[0], r.offset[1], r.offset[2]);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // scripts/bench.sh passes Google Benchmark flags to every bench_*: run all.
  const std::string what = argc > 1 && std::strncmp(argv[1], "--", 2) != 0 ? argv[1] : "all";
  const std::filesystem::path dir = argc > 2 && std::strncmp(argv[2], "--", 2) != 0 ? argv[2] : "/tmp";
  int rc = 0;
  if (what == "hex" || what == "all") rc |= bench_hex(dir);
  if (what == "tet" || what == "all") rc |= bench_tet();
  // The octree at the tet's resolution (1.88 µm), at twice it (0.94 µm),
  // where the walls are twice as many voxels thick, and at the volume's own
  // pixel (0.47 µm, 134 M voxels: "octree-fine", not in "all").
  using mesh::OctreeBalance;
  if (what == "octree" || what == "all") {
    for (OctreeBalance b : {OctreeBalance::kFace, OctreeBalance::kFull}) rc |= bench_octree(4, 8, b) | bench_octree(2, 16, b);
    rc |= bench_octree(2, 16, OctreeBalance::kFace, 0);
  }
  if (what == "octree-fine") {
    for (int surface_level : {15, 1, 0}) rc |= bench_octree(1, 32, OctreeBalance::kFace, surface_level);
  }
  return rc;
}
