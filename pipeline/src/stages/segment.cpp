// SPDX-License-Identifier: AGPL-3.0-or-later
// The segment stage of SectionPipeline: resampled into the reference frame,
// the section is cut with its own threshold (matched to the last good
// section's walls when its lumens are clipped).
#include "stages/segment.h"

#include <optional>

#include <opencv2/core.hpp>

#include "stages/pipeline_state.h"
#include "stages/stage_support.h"

namespace wood3d::pipeline {

using stages::kDensityToByte;

stages::Segmentation stages::segment_reference(const cv::Mat& warped8, const cv::Mat& coverage, cv::Rect roi,
                                               ThresholdMethod method, double cut_in_bytes, double threshold,
                                               const Thresholder& thresholder) {
  cv::Mat mask_full;
  if (method == ThresholdMethod::kOtsu) {
    cv::compare(warped8, cut_in_bytes, mask_full, cv::CMP_GT);
  } else {
    cv::Mat density_ref;
    warped8.convertTo(density_ref, CV_32F, 1.0 / kDensityToByte);
    mask_full = thresholder.apply_fixed(density_ref, threshold);
  }
  Segmentation out;
  // A compact copy only when the ROI is part of the image.
  out.mask = roi.size() == warped8.size() ? mask_full : mask_full(roi).clone();
  cv::Mat shown_wall;
  cv::bitwise_and(out.mask, coverage, shown_wall);
  const int shown = cv::countNonZero(coverage);
  out.porosity = shown > 0 ? 1.0 - static_cast<double>(cv::countNonZero(shown_wall)) / shown : 0.0;
  return out;
}

// Resampled as 8-bit (kDensityToByte): the fixed-point warp is several
// times faster than the float one.
cv::Mat SectionPipeline::segment(const cv::Mat& density, SectionResult& out) {
  State& s = *state_;
  density.convertTo(s.density8, CV_8U, kDensityToByte);
  s.resample.warp(s.density8, s.warped8);
  cv::Mat coverage = s.resample.coverage(s.roi);
  const bool saturated = out.saturated_share >= stages::kSaturatedShare;
  const double cut_in_bytes = matched_cut(s.warped8, coverage, saturated, out);
  stages::Segmentation seg = stages::segment_reference(s.warped8, coverage, s.roi, config_.threshold.method, cut_in_bytes,
                                                       out.threshold, s.thresholder);
  out.mask = std::move(seg.mask);
  out.porosity = seg.porosity;
  return coverage;
}

// Lumens at the white point: the light a clear pixel would have given is
// cut off, so the flat field reads too dark, and a wall edge pixel mostly
// clear reads as clear as a lumen. The half-covered level cannot be placed
// from this section's own pixels. 15 µm away, the previous good section
// shows nearly the same walls, so the cut is the one that gives this section
// that section's wall share where the two overlap (cut_for_wall_share,
// threshold.h; measured in docs/pipeline.md: the matched sections' porosity
// errors are those of the unclipped ones). Not for a failed section, whose
// place in the reference frame is not known; a doubtful one (the same slide
// again, a bubble) still matches: the tiles a defect moves are left out.
// Otsu only: the binary filter's and Sauvola's limits are the user's or
// their own statistics'. Returns the cut in 1/kDensityToByte.
double SectionPipeline::matched_cut(const cv::Mat& warped8, const cv::Mat& coverage, bool saturated, SectionResult& out) {
  State& s = *state_;
  double cut_in_bytes = out.threshold * kDensityToByte;
  if (!saturated || out.verdict == Verdict::kFailed || s.pushed == 0 || config_.threshold.method != ThresholdMethod::kOtsu)
    return cut_in_bytes;
  cv::Mat common;
  cv::bitwise_and(coverage, s.previous_coverage, common);
  // Clipping only ever makes edge pixels read clearer, so the matched cut
  // may lower the section's own threshold, never raise it.
  if (const std::optional<int> cut = cut_for_wall_share(warped8(s.roi), common, s.previous_ref_mask)) {
    out.threshold_matched = true;
    if (*cut < cut_in_bytes) {
      cut_in_bytes = *cut;  // exactly the matched count: cut / 100 * 100 need not be
      out.threshold = *cut / kDensityToByte;
    }
  }
  return cut_in_bytes;
}

}  // namespace wood3d::pipeline
