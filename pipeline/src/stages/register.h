// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The register stage of SectionPipeline (its member functions are in
// register.cpp): what is testable on its own. Private to the pipeline
// library.

#include <opencv2/core/types.hpp>

#include "wood3d/base/affine2.h"

namespace wood3d::pipeline::stages {

// A plausible section-to-section motion for images of `size`: scales within
// 10 %, a turn under 10 degrees, a shift under half the image plus 200 px.
// Anything else is a failed fit.
bool plausible_motion(const Affine2& a, cv::Size size);

}  // namespace wood3d::pipeline::stages
