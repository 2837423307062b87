// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The pictures in OUT/preview/, drawn with OpenCV (no plotting library).
// OpenCV exceptions stop here and come back as a Status. All images are RGB.
//
// Overlays show two consecutive sections' walls in two colours: magenta for
// the first, green for the second, white where both are wall, black where
// both are lumen. Well registered sections are mostly white and black; a
// shift shows as magenta and green fringes. "Before" uses the raw sections as
// captured; the pipeline does not keep their masks, so they are recomputed
// here the way the pipeline's prefilter makes them: its colour normalisation
// (stain estimated on the first of the two and tracked to the second) and
// the section's own threshold. "After" uses the pipeline's result masks (ROI,
// reference frame), greyed where the two warped sections do not both have
// data. Before and after thus differ by the registration only.

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/affine2.h"
#include "wood3d/base/image.h"
#include "wood3d/base/status.h"
#include "wood3d/pipeline/section_pipeline.h"

namespace wood3d::report {

// A copy of a CV_8UC1 or CV_8UC3 (R,G,B) matrix as an ImageU8.
ImageU8 image_from_mat(const cv::Mat& m);

// Wall masks (CV_8UC1, 255 = wall) of two raw RGB sections as captured,
// thresholded with their pipeline thresholds.
struct WallPair {
  cv::Mat first, second;
};
Result<WallPair> as_captured_walls(const cv::Mat& rgb_first, double threshold_first, const cv::Mat& rgb_second,
                                   double threshold_second, const pipeline::PipelineConfig& config);

// Where both sections have image data in the reference frame, within the
// ROI (CV_8UC1, 255 = covered by both): outside it a registered mask shows
// the empty border of the warp, not the specimen.
Result<cv::Mat> common_coverage(cv::Size image_size, const Affine2& first_to_reference,
                                const Affine2& second_to_reference, const cv::Rect& roi);

// Intersection over union of the wall phase of two same-sized masks, counted
// where `within` is non-zero (everywhere when it is empty).
double wall_iou(const cv::Mat& a, const cv::Mat& b, const cv::Mat& within = cv::Mat());

// The two-colour overlay, with `caption` lines in a strip below. Pixels
// outside `covered` (when given) are grey.
Result<ImageU8> overlay_image(const cv::Mat& walls_first, const cv::Mat& walls_second, const cv::Mat& covered,
                              const std::vector<std::string>& caption);

// Lumen contours (mask pixels of the ROI, coloured by tracked id) and the ROI
// drawn over the registered section.
Result<ImageU8> segmentation_image(const cv::Mat& registered_rgb, const cv::Rect& roi, cv::Size mask_size,
                                   const std::vector<pipeline::LumenContour>& contours,
                                   const std::vector<std::string>& caption);

// A section's displacement field beyond the affine: its magnitude as a
// colour map (0 to `scale_px`, viridis-like), arrows on a coarse grid
// (drawn 10 times longer than they are) and a scale bar in the caption.
Result<ImageU8> field_image(const pipeline::DisplacementField& field, double scale_px,
                            const std::vector<std::string>& caption);

struct StackPoint {
  double confidence = 0;
  double threshold = 0;      // the smoothed one the section used
  double raw_threshold = 0;  // the section's own
  pipeline::Verdict verdict = pipeline::Verdict::kOk;
};
// Confidence (left axis, 0..1, with the low/failed limits dashed) and
// threshold (right axis) against the section index.
Result<ImageU8> stack_plot_image(const std::vector<StackPoint>& points, double low_confidence,
                                 double failed_confidence, const std::string& threshold_label);

}  // namespace wood3d::report
