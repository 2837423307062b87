// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Small helpers shared by the simulator tests: render a slide of a specimen
// without going through the camera, and measure lumens in a label image.

#include <opencv2/core.hpp>
#include <vector>

#include "wood3d/base/image.h"
#include "wood3d/hal/camera_settings.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::testing {

inline sim::RenderedSection render_plain(const sim::Specimen& specimen, const sim::SectionConditions& c,
                                         bool noise = false, std::uint64_t noise_seed = 1) {
  sim::SectionRenderer renderer(specimen);
  sim::RenderedSection out;
  sim::RenderOptions options;
  options.noise = noise;
  options.noise_seed = noise_seed;
  renderer.render(c, hal::CameraSettings{}, options, &out);
  return out;
}

inline cv::Mat mat(const ImageU8& img) {
  return cv::Mat(img.height, img.width, img.channels == 3 ? CV_8UC3 : CV_8UC1,
                 const_cast<std::uint8_t*>(img.pixels.data()));
}

struct Lumen {
  double cx, cy;        // centroid, pixels
  int x0, y0, w, h;     // bounding box, pixels
  int area;             // pixels
  bool touches_border;
};

// Connected lumen regions (label 0) of a label image, 4-connected.
std::vector<Lumen> find_lumens(const ImageU8& labels);

}  // namespace wood3d::testing
