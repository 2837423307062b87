// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What happened to each slide before the camera saw it: which physical section
// it carries, where it lies, how it was stained and lit, and which defects it
// has. Drawn from the seed, slide by slide, so a slide's conditions do not
// depend on when or how often it is imaged.
//
// Thread-safety: SectionPlanner::at() is safe from several threads.

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "wood3d/base/affine2.h"
#include "wood3d/sim/distortion.h"
#include "wood3d/sim/disturbances.h"

namespace wood3d::sim {

inline constexpr double kPixelSizeUm = 0.47;       // the paper's 0,47 µm/pixel
inline constexpr double kSectionThicknessUm = 15.0;

struct SectionPose {
  double shift_x_px = 0, shift_y_px = 0;
  double rotation_deg = 0;
  double scale = 1;
};

enum class DefectKind : std::uint8_t { kTorn, kFold, kDust, kBubble };
const char* defect_name(DefectKind kind);

// Geometry in image pixels. Torn and dust: an irregular blob of `radius`
// around the centre. Bubble: a circle of `radius`. Fold: the band within
// `radius` of the line through the centre at `angle_rad`; the flap on one side
// is folded over onto the other.
struct Defect {
  DefectKind kind = DefectKind::kDust;
  double cx = 0, cy = 0;
  double radius = 0;
  double angle_rad = 0;
  std::uint64_t shape_seed = 0;
};

struct SectionConditions {
  int slide = 0;           // the n-th slide under the objective (n-th capture of a clean session)
  int physical = 0;        // which section of the block it carries
  double z_um = 0;         // physical * thickness
  bool repeated = false;   // same physical section as the previous slide
  bool skipped_one = false;  // the section before it was lost
  SectionPose pose;
  double illumination_gain = 1;
  double stain_intensity = 1;
  double white_balance[3] = {1, 1, 1};
  double defocus_sigma_px = 0;
  double vignetting_corner_loss = 0;
  std::vector<Defect> defects;
  SectionDistortion distortion;  // the section as mounted -> the block face (µm)

  // Specimen µm -> image pixels: the rigid part of the ground truth (the
  // pose of the slide), exact when the section is not distorted.
  Affine2 specimen_to_image(int width, int height) const;
  // The whole ground truth: the block point (µm) that image pixel p shows,
  // and the image pixel that shows block point b (the inverse).
  Point2 image_to_block(Point2 p, int width, int height) const;
  Point2 block_to_image(Point2 b, int width, int height) const;
};

class SectionPlanner {
 public:
  SectionPlanner(std::uint64_t seed, const Disturbances& disturbances, int width, int height);

  // Conditions of slide `slide` (>= 0). Slides are drawn in order on first
  // use (a pose depends on the previous one), then cached.
  SectionConditions at(int slide);
  const Disturbances& disturbances() const { return disturbances_; }

 private:
  SectionConditions draw(int slide, const SectionConditions* previous) const;
  SectionPose draw_pose(int slide, const SectionPose* previous) const;
  std::vector<Defect> draw_defects(int slide) const;
  SectionDistortion draw_distortion(int slide, const SectionConditions& c) const;

  std::uint64_t seed_;
  Disturbances disturbances_;
  int width_, height_;
  std::mutex mutex_;
  std::vector<SectionConditions> drawn_;  // guarded by mutex_
};

}  // namespace wood3d::sim
