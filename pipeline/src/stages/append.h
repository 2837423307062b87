// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The append stage of SectionPipeline: the section's slice of the volume
// (SectionPipeline's members for it, and for keeping the section as the
// next template, are in append.cpp). Private to the pipeline library.

#include <opencv2/core/mat.hpp>

namespace wood3d::pipeline::stages {

// The volume's slice of a mask (255 wall): the mask itself, or with bin > 1
// binned to `size` by the area mean, wall where more than half is wall.
cv::Mat volume_slice(const cv::Mat& mask, int bin, cv::Size size);

}  // namespace wood3d::pipeline::stages
