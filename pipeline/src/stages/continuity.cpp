// SPDX-License-Identifier: AGPL-3.0-or-later
// Continuity with the previous section, registered and as captured; and a
// local disagreement large enough to be a tear, a fold or a bubble.
#include "stages/continuity.h"

#include <algorithm>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "stages/pipeline_state.h"

namespace wood3d::pipeline {

// Counted a band of rows at a time, so the intermediate masks stay in the
// cache instead of being four full-size images (bands wide enough that the
// calls cost nothing).
double stages::lumen_iou(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where) {
  constexpr int kBand = 128;
  cv::Mat both, either;
  std::int64_t n_both = 0, n_either = 0;
  for (int y0 = 0; y0 < a.rows; y0 += kBand) {
    const cv::Range rows(y0, std::min(a.rows, y0 + kBand));
    cv::max(a.rowRange(rows), b.rowRange(rows), both);    // lumen in both: the larger is 0
    cv::min(a.rowRange(rows), b.rowRange(rows), either);  // lumen in either: the smaller is 0
    cv::compare(both, 0, both, cv::CMP_EQ);
    cv::compare(either, 0, either, cv::CMP_EQ);
    if (!where.empty()) {
      cv::bitwise_and(both, where.rowRange(rows), both);  // 255 & w is w: non-zero where w is
      cv::bitwise_and(either, where.rowRange(rows), either);
    }
    n_both += cv::countNonZero(both);
    n_either += cv::countNonZero(either);
  }
  return n_either == 0 ? 1.0 : static_cast<double>(n_both) / static_cast<double>(n_either);
}

void SectionPipeline::compare_with_previous(const cv::Mat& coverage, const cv::Mat& raw_mask, const cv::Mat& own_wall,
                                            SectionResult& out) {
  State& s = *state_;
  cv::Mat common;
  cv::bitwise_and(coverage, s.previous_coverage, common);
  out.continuity_registered = stages::lumen_iou(out.mask, s.previous_ref_mask, common);
  out.continuity_unregistered = stages::lumen_iou(raw_mask, s.previous_raw_mask, cv::Mat());
  if (out.verdict != Verdict::kOk) return;
  const int largest = largest_disagreement_px(out.mask, s.previous_ref_mask, common);
  if (largest > stages::kDisagreementPx) {
    out.verdict = Verdict::kLowConfidence;
    out.note = "a region of " + std::to_string(largest) + " px disagrees with the previous section (tear, fold or bubble?)";
  } else if (const LumenMerge merge = lumen_merge_as_captured(own_wall, s.previous_good_wall, out.to_reference, s.previous_to_ref,
                                                               &out.field, &s.previous_field);
             merge.lumens >= stages::kTearLumens && merge.lost_wall_px >= stages::kTearLostWallPx) {
    out.verdict = Verdict::kLowConfidence;
    out.note = std::to_string(merge.lumens) + " lumens of the previous section run into one, " +
               std::to_string(merge.lost_wall_px) + " px of wall gone between them (a tear?)";
  }
}

}  // namespace wood3d::pipeline
