// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Where a section is, when its mask does not say: a registered mask or a
// label volume stores the void around a section like lumen (0). Lumen
// components that touch the image border and are larger than any lumen can
// be (`min_void_um2`; walnut's largest vessels are ~0.03 mm²) are taken to be
// void, the rest is the section.

#include <opencv2/core/mat.hpp>

namespace wood3d::anatomy {

inline constexpr double kDefaultMinVoidUm2 = 0.1e6;  // 0.1 mm²

// `wall` CV_8UC1 nonzero = wall. Returns CV_8UC1 255 where the section is,
// or an empty Mat when nothing is void (the whole image).
cv::Mat section_coverage(const cv::Mat& wall, double pixel_um, double min_void_um2 = kDefaultMinVoidUm2);

}  // namespace wood3d::anatomy
