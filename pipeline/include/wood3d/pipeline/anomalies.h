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

}  // namespace wood3d::pipeline
