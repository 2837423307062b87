// SPDX-License-Identifier: AGPL-3.0-or-later
// How long the simulated camera takes to render one 1280x1024 section, with
// every disturbance on, on one core (target: <= 30 ms), and what writing it
// as a PNG costs on top; and a section's coverage as a PNG.

#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "wood3d/base/png.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace {

using namespace wood3d;

void BM_RenderSection(benchmark::State& state) {
  const auto species = static_cast<sim::Species>(state.range(0));
  const auto specimen = sim::make_specimen(species, 1);
  // Arg 1: the section's distortion (rendered per pixel through its map);
  // without it, the reference the other timings are compared against.
  sim::Disturbances disturbances;
  disturbances.distortion = state.range(1) != 0;
  sim::SectionPlanner planner(1, disturbances, 1280, 1024);
  const sim::SectionRenderer renderer(*specimen);
  const hal::CameraSettings settings;
  sim::RenderOptions options;
  sim::RenderedSection out;
  int slide = 0;
  for (auto _ : state) {
    options.noise_seed = static_cast<std::uint64_t>(slide);
    renderer.render(planner.at(slide % 64), settings, options, &out);
    benchmark::DoNotOptimize(out.rgb.pixels.data());
    ++slide;
  }
  state.SetLabel(std::string(sim::species_name(species)) + (disturbances.distortion ? ", distorted" : ""));
}
BENCHMARK(BM_RenderSection)
    ->Args({0, 0})->Args({1, 0})->Args({2, 0})->Args({0, 1})->Args({1, 1})
    ->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_EncodePng(benchmark::State& state) {
  const auto specimen = sim::make_specimen(sim::Species::kSpruce, 1);
  sim::SectionPlanner planner(1, sim::Disturbances{}, 1280, 1024);
  sim::RenderedSection out;
  sim::SectionRenderer(*specimen).render(planner.at(0), hal::CameraSettings{}, {}, &out);
  for (auto _ : state) {
    auto bytes = encode_png_fast(out.rgb, PngCompression::kFast);
    benchmark::DoNotOptimize(bytes);
  }
}
BENCHMARK(BM_EncodePng)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// A section's coverage (255 inside a turned rectangle, 0 around it), as the
// pipeline writes it beside each mask: Huffman-only (kFast) against kRuns.
void BM_EncodeCoveragePng(benchmark::State& state) {
  ImageU8 img(1280, 1024, 1, 0);
  cv::Mat m(1024, 1280, CV_8U, img.pixels.data());
  cv::fillConvexPoly(m, std::vector<cv::Point>{{23, 9}, {1279, 31}, {1262, 1023}, {0, 1004}}, cv::Scalar(255));
  const PngCompression mode = state.range(0) == 0 ? PngCompression::kFast : PngCompression::kRuns;
  std::size_t bytes = 0;
  for (auto _ : state) {
    auto png = encode_png_fast(img, mode);
    bytes = png->size();
    benchmark::DoNotOptimize(png);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_EncodeCoveragePng)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
