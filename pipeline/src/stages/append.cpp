// SPDX-License-Identifier: AGPL-3.0-or-later
// The last stage of SectionPipeline: the slice appended to the volume, and
// a good section kept as what the next ones are matched against.
#include "stages/append.h"

#include <opencv2/imgproc.hpp>

#include "stages/pipeline_state.h"

namespace wood3d::pipeline {

cv::Mat stages::volume_slice(const cv::Mat& mask, int bin, cv::Size size) {
  if (bin <= 1) return mask;
  cv::Mat f;
  mask.convertTo(f, CV_32F, 1.0 / 255.0);
  cv::resize(f, f, size, 0, 0, cv::INTER_AREA);
  return f > 0.5;
}

Status SectionPipeline::append(const SectionResult& out) {
  State& s = *state_;
  return s.volume->append(stages::volume_slice(out.mask, config_.bin, cv::Size(s.volume->width(), s.volume->height())));
}

// Only good sections become templates; a failed or doubtful one is kept
// but the chain continues from the last good section.
// (A replay keeps no templates: its maps are given.)
void SectionPipeline::keep_as_template(const cv::Mat& coverage, const cv::Mat& own_wall, const cv::Mat& reg8,
                                       const cv::Mat& raw_mask, const SectionResult& out) {
  State& s = *state_;
  if (s.pushed == 0 || out.verdict == Verdict::kOk) {
    s.previous = s.candidate;
    s.previous_to_ref = out.to_reference;
    s.previous_field = out.field;
    s.previous_ref_mask = out.mask;
    coverage.copyTo(s.previous_coverage);  // resample.coverage is written again by the next section
    s.previous_good_wall = own_wall;
    if (s.pushed == 0 || out.index - s.keyframe_index >= config_.keyframe_interval) {
      s.keyframe = s.candidate;
      s.keyframe_to_ref = out.to_reference;
      s.keyframe_index = out.index;
    }
    if (config_.elastic.mode != Deformation::kNone && given_ == nullptr) {
      s.resample.warp(reg8, s.registered_reg);
      s.window.add(s.registered_reg, s.resample.coverage);
      s.shape.add(out.relative_field, out.field);
    }
  }
  s.previous_raw_mask = raw_mask;
}

}  // namespace wood3d::pipeline
