// SPDX-License-Identifier: AGPL-3.0-or-later
// The per-section anatomy measures on a 1280x1024 simulated section's true
// labels, on one core (issue 17: <= 10 ms per section), beside the render
// reference of bench_render (a clean spruce section) measured in the same run:
// the machine's speed drifts by 2x between days, the ratio does not. The
// OpenCV calls the run-based labelling and the bounded distance transform
// replaced are timed alone too, for comparison (docs/anatomy.md).

#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "wood3d/anatomy/local_thickness.h"
#include "wood3d/anatomy/section_measures.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace {

using namespace wood3d;

// The clean render of slide 0 (bench_render's reference has every
// disturbance but distortion on; this is that reference).
sim::RenderedSection rendered(sim::Species species) {
  const auto specimen = sim::make_specimen(species, 1);
  sim::Disturbances d;
  d.distortion = false;
  sim::SectionPlanner planner(1, d, 1280, 1024);
  sim::RenderedSection out;
  sim::SectionRenderer(*specimen).render(planner.at(0), hal::CameraSettings{}, {}, &out);
  return out;
}

cv::Mat wall_of(sim::Species species) {
  sim::RenderedSection r = rendered(species);
  return cv::Mat(r.labels.height, r.labels.width, CV_8U, r.labels.pixels.data()).clone();
}

// The wall as the daemon's pipeline leaves a registered section: turned by
// 3 degrees and shifted by (120, 80) px (about 200 000 px without tissue, as
// on the README station session's registered masks), and its coverage as
// the pipeline knows it (where the section's image reaches; the daemon
// measures within it).
struct Registered {
  cv::Mat wall, coverage;
};
Registered registered_like(const cv::Mat& wall) {
  cv::Mat m = cv::getRotationMatrix2D(cv::Point2f(640, 512), 3.0, 1.0);
  m.at<double>(0, 2) += 120, m.at<double>(1, 2) += 80;
  Registered r;
  cv::warpAffine(wall, r.wall, m, wall.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::warpAffine(cv::Mat(wall.size(), CV_8U, cv::Scalar(255)), r.coverage, m, wall.size(), cv::INTER_NEAREST,
                 cv::BORDER_CONSTANT, cv::Scalar(0));
  return r;
}

void BM_RenderReference(benchmark::State& state) {
  const auto specimen = sim::make_specimen(sim::Species::kSpruce, 1);
  sim::Disturbances disturbances;
  disturbances.distortion = false;
  sim::SectionPlanner planner(1, disturbances, 1280, 1024);
  const sim::SectionRenderer renderer(*specimen);
  sim::RenderOptions options;
  sim::RenderedSection out;
  int slide = 0;
  for (auto _ : state) {
    options.noise_seed = static_cast<std::uint64_t>(slide);
    renderer.render(planner.at(slide % 64), hal::CameraSettings{}, options, &out);
    benchmark::DoNotOptimize(out.rgb.pixels.data());
    ++slide;
  }
  state.SetLabel("bench_render's BM_RenderSection/0/0 (spruce)");
}
BENCHMARK(BM_RenderReference)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_MeasureSection(benchmark::State& state) {
  cv::setNumThreads(0);  // one core: OpenCV runs everything on the calling thread
  const auto species = static_cast<sim::Species>(state.range(0));
  const bool registered = state.range(2) != 0;
  const Registered input = registered ? registered_like(wall_of(species)) : Registered{wall_of(species), cv::Mat()};
  const cv::Mat& wall = input.wall;
  const cv::Mat& coverage = input.coverage;
  anatomy::MeasureOptions o;
  o.pixel_um = sim::kPixelSizeUm;
  o.thickness_stride = static_cast<int>(state.range(1));
  int lumens = 0;
  for (auto _ : state) {
    Result<anatomy::SectionMeasures> r = anatomy::measure_section(wall, coverage, o);
    if (!r.is_ok()) state.SkipWithError(r.status().to_string().c_str());
    lumens = r.is_ok() ? r->lumens_complete : 0;
    benchmark::DoNotOptimize(lumens);
  }
  state.SetLabel(std::string(sim::species_name(species)) + ", " + std::to_string(lumens) + " complete lumens, " +
                 (o.thickness_stride == 0 ? std::string("no local thickness")
                                          : "local thickness at stride " + std::to_string(o.thickness_stride)) +
                 (registered ? ", registered (partial coverage)" : ""));
}
// Args: species (0 spruce, 1 walnut), local thickness stride (0: off; 2: the
// default, `wood3d anatomy`'s; 8: the daemon's), 1: as a registered section
// (partial coverage).
BENCHMARK(BM_MeasureSection)->Args({0, 2, 0})->Args({1, 2, 0})->Args({0, 0, 0})->Args({1, 0, 0})->Args({0, 1, 0})
    ->Args({0, 4, 0})->Args({1, 4, 0})->Args({0, 4, 1})->Args({1, 4, 1})->Args({0, 0, 1})
    ->Args({0, 8, 0})->Args({1, 8, 0})->Args({0, 8, 1})->Args({1, 8, 1})
    ->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_LocalThickness(benchmark::State& state) {
  cv::setNumThreads(0);
  const cv::Mat wall = wall_of(sim::Species::kSpruce);
  for (auto _ : state) benchmark::DoNotOptimize(anatomy::local_thickness(wall, {}).data);
}
BENCHMARK(BM_LocalThickness)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// The OpenCV calls alone, for comparison: 0 connected components, 1 precise
// distance transform, 2 labelled (Voronoi) distance transform.
void BM_OpenCvStage(benchmark::State& state) {
  cv::setNumThreads(0);
  const cv::Mat wall = wall_of(sim::Species::kSpruce);
  const cv::Mat lumen = wall == 0;
  cv::Mat out, labels, stats, centroids;
  for (auto _ : state) {
    if (state.range(0) == 0) cv::connectedComponentsWithStats(lumen, labels, stats, centroids, 4, CV_32S);
    if (state.range(0) == 1) cv::distanceTransform(wall, out, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    if (state.range(0) == 2) cv::distanceTransform(wall, out, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_CCOMP);
    benchmark::DoNotOptimize(out.data);
  }
  const char* names[] = {"connectedComponentsWithStats", "distanceTransform precise", "distanceTransform labelled"};
  state.SetLabel(names[state.range(0)]);
}
BENCHMARK(BM_OpenCvStage)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
