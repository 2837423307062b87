// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Finds what is on a section that is not stained wood: the defects of
// sectioning and mounting that registration and thresholding would
// otherwise take for cells.
//
// Two colour facts separate them. Safranin absorbs mostly green and blue, so
// every pixel of stained wood, wall, lumen or a mixture, has an optical
// density along one direction (the stain vector). Dust and the refracting
// rim of an air bubble absorb all colours alike: a density *across* the
// stain vector ("opaque"). A fold lays the section over itself, so where a
// wall lies over a wall the density along the stain vector is about twice
// that of a single wall ("double layer"); no single layer of wood can be
// that dense. Both are measured at half resolution (less noise, a quarter
// of the cost), cleaned of isolated pixels and grouped into regions.
//
// Thread-safety: stateless apart from its configuration.
#include <array>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/affine2.h"
#include "wood3d/pipeline/deformation.h"

namespace wood3d::pipeline {

enum class AnomalyKind { kOpaque, kDoubleLayer };
const char* anomaly_name(AnomalyKind kind);  // "opaque", "double_layer"

struct Anomaly {
  AnomalyKind kind = AnomalyKind::kOpaque;
  int area_px = 0;  // full-resolution pixels
  int parts = 1;    // a fold is found as many pieces along its band
  cv::Rect box;     // full-resolution pixels, in the section's own image, around all parts
  bool serious = false;  // large enough to doubt the section (AnomalyConfig)
};

struct AnomalyConfig {
  // Neutral optical density (linear light) above which a pixel is opaque.
  double opaque_od = 0.6;
  // Stain density, in units of the section's typical wall, above which a
  // pixel is a double layer.
  double double_layer_ratio = 1.6;
  // Smaller regions are ignored (noise, the odd dark pixel of a wall).
  int min_opaque_px = 60;
  int min_double_layer_px = 120;
  // What makes a section doubtful: an opaque region this large or this
  // wide (a bubble's ring is wide, a dust speck is small and compact: it is
  // reported but does not make the section doubtful), double layers
  // adding up to this much.
  int large_opaque_px = 800;
  int large_opaque_extent_px = 40;
  int large_double_layer_px = 1500;
  // ... or double layers in this many separate pieces, however small the
  // sum: a fold crossed by the image's edge or corner shows only a short
  // stretch of its band, but still one piece wherever a wall of the flap
  // lies over a wall. An unusually dark wall or a stain blotch is one place;
  // several separate places at twice a wall's density are a second layer.
  int double_layer_pieces = 3;
};

class AnomalyDetector {
 public:
  explicit AnomalyDetector(AnomalyConfig config = {}) : config_(config) {}

  // rgb: CV_8UC3 R,G,B as captured; log_background: log of the unstained
  // light per channel (CV_32FC3, any resolution: it is resized), as the
  // colour normaliser estimated it; stain: unit optical-density direction;
  // input_gamma: the encoding gamma of rgb.
  std::vector<Anomaly> find(const cv::Mat& rgb, const cv::Mat& log_background, const std::array<float, 3>& stain,
                            double input_gamma) const;

  // "double_layer 5200 px at 100,40 and opaque 180 px at ..."
  static std::string describe(const std::vector<Anomaly>& found);

 private:
  bool serious(const Anomaly& a) const;
  AnomalyConfig config_;
  // Half-size images kept from one section to the next (some 8 MB): the
  // first touch of a fresh page is dear, and whether freed blocks come
  // back depends on the heap's layout (this stage measured 2.3 or 6.3 ms
  // from the same code in two builds). So find() is not for two threads
  // at once on one detector.
  struct Scratch {
    cv::Mat half, background, stain_od, neutral_od, opaque, dense, near_opaque;
    std::vector<float> samples, walls;
  };
  mutable Scratch scratch_;
};

// -- Between two sections: a tear, a fold or a bubble (SectionPipeline's
// comparison of a section with the last good one).

// A tear takes the tissue out of a patch: there the lumens of the previous
// section run together into one void. Lumens never merge between sound
// sections (the walls between cells persist), so a lumen of this section
// that swallows two or more whole lumens of the previous one, with enough of
// the previous wall gone between them, is a tear.
struct LumenMerge {
  int lumens = 0;        // whole lumens of the previous section in one lumen of this one
  int lost_wall_px = 0;  // full-resolution pixels of the previous section's wall gone inside it
};

// The tear test works at quarter resolution: a block reads 0 only where all
// of its 4 x 4 pixels are lumen (an area mean of a 255 = wall mask), so
// walls thicken and lumens never join by the scaling.
cv::Mat quarter_wall(const cv::Mat& mask);

// The merge of most lost wall. cur_wall and prev_wall are quarter_wall()
// images of one frame, `inside` a mask of it: only that is compared, the
// rest counted as wall, so that a tear cut by an edge stays one region.
LumenMerge largest_lumen_merge(const cv::Mat& cur_wall, const cv::Mat& prev_wall, const cv::Mat& inside);

// The tear test on the sections as captured, not in the reference frame:
// the previous section's quarter wall image (its map into the reference
// frame prev_to_ref) is mapped into this section's image, and all that both
// images show is compared. A tear at the image edge often lies mostly
// outside the reference frame (the first section's field of view), where
// the registered masks do not reach.
// With the sections' fields (null or empty: the affine alone), the previous
// wall is brought through both whole maps: a distorted section's walls lie
// up to the two fields' difference (tens of pixels) from where the affines
// put them, enough to run two lumens together that are apart.
LumenMerge lumen_merge_as_captured(const cv::Mat& cur_wall, const cv::Mat& prev_wall, const Affine2& cur_to_ref,
                                   const Affine2& prev_to_ref, const DisplacementField* cur_field = nullptr,
                                   const DisplacementField* prev_field = nullptr);

// The largest region (full-resolution pixels, counted at 1/4 resolution
// after an opening) where two registered masks (255 = wall) disagree within
// `common`: a tapering tracheid closing its lumen changes ~4000 px; tears,
// folds and bubbles are larger.
int largest_disagreement_px(const cv::Mat& mask, const cv::Mat& previous_mask, const cv::Mat& common);

}  // namespace wood3d::pipeline
