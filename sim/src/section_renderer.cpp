// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/section_renderer.h"

#include <cmath>
#include <vector>

#include "optics.h"

namespace wood3d::sim {

CoverageTable::CoverageTable(double sigma_px) {
  // A pixel integrates over its own area (a box of variance 1/12) and the
  // defocus blur; together close to a Gaussian.
  const double sigma = std::sqrt(sigma_px * sigma_px + 1.0 / 12.0);
  const int n = static_cast<int>(2 * kRange * kStepsPerPx) + 1;
  table_.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double d = i / static_cast<double>(kStepsPerPx) - kRange;
    table_[static_cast<std::size_t>(i)] = static_cast<float>(0.5 * std::erfc(-d / (sigma * std::sqrt(2.0))));
  }
}

SectionRenderer::SectionRenderer(const Specimen& specimen, SensorModel sensor)
    : specimen_(specimen), sensor_(sensor) {}

void SectionRenderer::render(const SectionConditions& conditions, const hal::CameraSettings& settings,
                             const RenderOptions& options, RenderedSection* out) const {
  const int w = settings.width, h = settings.height;
  out->specimen_to_image = conditions.specimen_to_image(w, h);
  const Affine2 to_specimen = out->specimen_to_image.inverse();
  const double px_per_um = conditions.pose.scale / kPixelSizeUm;

  // Scratch planes are kept per thread: a fresh 10 MB a section would cost
  // more in page faults than some of the rendering.
  thread_local OpticalImage optical;
  optical.width = w;
  optical.height = h;
  const auto count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  // With tissue, every coverage and label pixel is written below: no clearing.
  if (options.tissue) {
    optical.coverage.resize(count);
    out->labels.reshape(w, h, 1);
  } else {
    optical.coverage.assign(count, 0.0f);
    out->labels.reset(w, h, 1, 0);
  }
  optical.tissue.assign(count, options.tissue ? 1 : 0);
  optical.factor.clear();
  out->defect_mask.reset(w, h, 1, 0);

  if (options.tissue) {
    const std::unique_ptr<SpecimenSlice> slice = specimen_.slice(conditions.z_um);
    const CoverageTable coverage(conditions.defocus_sigma_px);
    std::vector<float> distance(static_cast<std::size_t>(w));
    std::vector<double> xs, ys;
    const SectionDistortion& distortion = conditions.distortion;
    const bool distorted = distortion.active();
    if (distorted) xs.resize(static_cast<std::size_t>(w)), ys.resize(static_cast<std::size_t>(w));
    const double dx = to_specimen.m[0][0], dy = to_specimen.m[1][0];  // one pixel to the right
    // Anti-aliasing only: a block µm covers sqrt(1 - c) as many pixels across
    // a compressed section on average. The labels' sign is exact either way.
    const float px_per_block_um = static_cast<float>(px_per_um * std::sqrt(1.0 - distortion.compression));
    for (int y = 0; y < h; ++y) {
      const Point2 start = to_specimen.apply({0.0, static_cast<double>(y)});
      if (distorted) {
        distortion.to_block_row(start, {dx, dy}, w, xs.data(), ys.data());
        slice->wall_distance_points(xs.data(), ys.data(), w, distance.data());
      } else {
        slice->wall_distance_row(start.x, start.y, dx, dy, w, distance.data());
      }
      float* cov = optical.coverage.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
      std::uint8_t* label = out->labels.row(y);
      for (int x = 0; x < w; ++x) {
        const float d_px = distance[static_cast<std::size_t>(x)] * px_per_block_um;
        cov[x] = coverage(d_px);
        label[x] = d_px > 0 ? 255 : 0;
      }
    }
    if (!conditions.defects.empty()) {
      paint_defects(conditions.defects, *slice, to_specimen, distortion, px_per_um, conditions.defocus_sigma_px, optical,
                    out->defect_mask);
    }
  }
  expose(optical, conditions, settings, sensor_, options.noise, options.noise_seed, out->rgb);
}

}  // namespace wood3d::sim
