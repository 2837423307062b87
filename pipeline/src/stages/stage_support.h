// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What the stages of SectionPipeline (pipeline/src/stages/) share: their
// clock, the 8-bit scale of a density image, and the note formatting.
// Private to the pipeline library.

#include <chrono>
#include <cstdio>
#include <string>

#include <opencv2/core/matx.hpp>

#include "wood3d/base/affine2.h"

namespace wood3d::pipeline::stages {

using Clock = std::chrono::steady_clock;

// Milliseconds since `t`, which becomes now: one call per stage.
inline double ms_since(Clock::time_point& t) {
  const auto now = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - t).count();
  t = now;
  return ms;
}

// Density as 8 bits: density x 100 (0..2.55). OpenCV's fixed-point bilinear
// warp is several times faster than the float one, and a step of 0.01 of a
// wall's density is far below the noise.
constexpr double kDensityToByte = 100.0;

// A section with this share of its pixels at the white point has its lumens
// clipped (colour.h); an unclipped one has almost none there.
constexpr double kSaturatedShare = 0.02;

inline cv::Matx23d to_cv(const Affine2& a) {
  return {a.m[0][0], a.m[0][1], a.m[0][2], a.m[1][0], a.m[1][1], a.m[1][2]};
}

// v with `digits` decimals, for the notes.
inline std::string fixed(double v, int digits) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

}  // namespace wood3d::pipeline::stages
