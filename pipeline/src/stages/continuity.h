// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The comparison of a section with the last good one (SectionPipeline's
// members for it are in continuity.cpp; the tear test itself is with the
// anomalies, anomalies.h). Private to the pipeline library.

#include <opencv2/core/mat.hpp>

namespace wood3d::pipeline::stages {

// Global IoU of the lumen phase (mask == 0) of two masks of the same size,
// within `where` (all pixels when empty); 1 when neither has a lumen there.
double lumen_iou(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where);

// Disagreements larger than this (largest_disagreement_px) and merges of at
// least kTearLumens lumens with kTearLostWallPx of wall gone
// (lumen_merge_as_captured) make a section doubtful.
constexpr int kDisagreementPx = 9000;
constexpr int kTearLumens = 2;
constexpr int kTearLostWallPx = 1000;

}  // namespace wood3d::pipeline::stages
