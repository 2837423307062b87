// SPDX-License-Identifier: AGPL-3.0-or-later
// The 3D anatomy measures of a 200-section 1280x1024 session (issue 17: <= 2
// minutes on one core, peak memory <= 2x the volume), on the simulator's
// true spruce labels binned 2 x 2 (640 x 512 x 200 voxels of 0.94 x 0.94 x
// 15 um), beside the render reference of bench_render measured in the same
// run (the machine's speed drifts between days; the ratio does not).
// Prints each measure's time and the resident memory before and after
// (VmHWM: the peak). Run under `taskset -c 1` and `/usr/bin/time -v`.
//
//   bench_anatomy_volume [sections=200] [bin=2] [species=spruce|walnut]

#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>

#include "wood3d/anatomy/coverage.h"
#include "wood3d/anatomy/section_measures.h"
#include "wood3d/anatomy/volume_measures.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace {

using namespace wood3d;

// CPU seconds of this process (the machine is shared: wall time is not ours).
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// /proc/self/status's value for `key` (kB).
long status_kb(const std::string& key) {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(key + ":", 0) == 0) return std::atol(line.c_str() + key.size() + 1);
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  const int sections = argc > 1 ? std::atoi(argv[1]) : 200, bin = argc > 2 ? std::atoi(argv[2]) : 2;
  const sim::Species species = argc > 3 && std::string(argv[3]) == "walnut" ? sim::Species::kWalnut : sim::Species::kSpruce;
  const auto specimen = sim::make_specimen(species, 1);
  const sim::SectionRenderer renderer(*specimen);
  sim::RenderedSection out;
  // The reference: bench_render's section (every disturbance but distortion).
  sim::Disturbances reference;
  reference.distortion = false;
  sim::SectionPlanner reference_plan(1, reference, 1280, 1024);
  double t0 = cpu_seconds();
  constexpr int kReference = 10;
  for (int k = 0; k < kReference; ++k) {
    sim::RenderOptions options;
    options.noise_seed = static_cast<std::uint64_t>(k);
    renderer.render(reference_plan.at(k), hal::CameraSettings{}, options, &out);
  }
  const double reference_s = (cpu_seconds() - t0) / kReference;
  std::printf("render reference (bench_render's BM_RenderSection/0/0): %.1f ms CPU per section\n", 1e3 * reference_s);
  // The session: true labels of sections in register (no motion, no distortion).
  sim::Disturbances still;
  still.motion = still.distortion = still.noise = still.defocus = false;
  sim::SectionPlanner planner(1, still, 1280, 1024);
  anatomy::VoxelVolume v;
  const double pixel_um = 0.47;
  v.x_um = v.y_um = pixel_um * bin, v.z_um = 15.0;
  for (int k = 0; k < sections; ++k) {
    renderer.render(planner.at(k), hal::CameraSettings{}, {}, &out);
    const cv::Mat wall(out.labels.height, out.labels.width, CV_8U, out.labels.pixels.data());
    const cv::Mat coverage = anatomy::section_coverage(wall, pixel_um);
    const Status s = anatomy::append_binned_section(v, wall, coverage, bin);
    if (!s.is_ok()) return std::fprintf(stderr, "%s\n", s.to_string().c_str()), 1;
    if (k == 0) {  // the 2D measures of the first section, for comparison
      anatomy::MeasureOptions o;
      o.pixel_um = pixel_um;
      const Result<anatomy::SectionMeasures> m2 = anatomy::measure_section(wall, coverage, o);
      if (m2.is_ok())
        std::printf("section 0 in 2D (full resolution): porosity %.4f, local thickness mean %.3f um median %.3f um, D %.4f\n",
                    m2->porosity, m2->local_thickness_um.mean, m2->local_thickness_um.median, m2->box_dimension);
    }
  }
  const long rss_before = status_kb("VmRSS");
  std::printf("volume %dx%dx%d (bin %d), %.1f MB at 1 byte/voxel; unbinned %.1f MB; RSS before the 3D measures %.1f MB\n",
              v.width, v.height, v.depth, bin, static_cast<double>(v.size()) / 1e6,
              static_cast<double>(v.size()) * bin * bin / 1e6, static_cast<double>(rss_before) / 1e3);
  t0 = cpu_seconds();
  Result<anatomy::VolumeMeasures> m = anatomy::measure_volume(v);
  const double total_s = cpu_seconds() - t0;
  if (!m.is_ok()) return std::fprintf(stderr, "%s\n", m.status().to_string().c_str()), 1;
  const double wall_ms = m->ms_surface + m->ms_thickness + m->ms_euler + m->ms_box_counting;
  std::printf("3D measures: %.2f s CPU = %.0f render-reference sections (wall-clock shares: surface+anisotropy %.0f %%, "
              "thickness %.0f %%, Euler %.0f %%, box counting %.0f %%)\n",
              total_s, total_s / reference_s, 100 * m->ms_surface / wall_ms, 100 * m->ms_thickness / wall_ms,
              100 * m->ms_euler / wall_ms, 100 * m->ms_box_counting / wall_ms);
  std::printf("peak RSS (VmHWM) %.1f MB = %.2f x the binned volume, %.2f x the unbinned\n", static_cast<double>(status_kb("VmHWM")) / 1e3,
              static_cast<double>(status_kb("VmHWM")) * 1e3 / static_cast<double>(v.size()),
              static_cast<double>(status_kb("VmHWM")) * 1e3 / static_cast<double>(v.size() * bin * bin));
  std::printf("porosity %.4f, surface/volume %.1f /mm, thickness mean %.3f um sd %.3f, Euler wall %lld lumen %lld, "
              "wall contribution %.2f (Conn.D %.1f /mm3), DA %.3f "
              "(main %.2f %.2f %.2f), D %.4f (R2 %.5f, boxes %d-%d)\n",
              m->porosity, m->surface_per_volume_per_mm, m->thickness_um.mean, m->thickness_um.sd, m->euler.wall_26,
              m->euler.lumen_6, m->euler_contribution, m->connectivity_density_per_mm3, m->anisotropy.degree, m->anisotropy.main_direction[0], m->anisotropy.main_direction[1],
              m->anisotropy.main_direction[2], m->box_counting.dimension, m->box_counting.r2, m->box_counting.fit_min,
              m->box_counting.fit_max);
  return 0;
}
