// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/section_plan.h"

#include <algorithm>
#include <cmath>

#include "wood3d/sim/random.h"

namespace wood3d::sim {
namespace {

constexpr double kPi = 3.141592653589793;
// Independent random streams, one per purpose, so that switching one
// disturbance off leaves every other draw unchanged.
constexpr std::uint64_t kPoseStream = 0x504F5345;     // "POSE"
constexpr std::uint64_t kSequenceStream = 0x53455155;  // "SEQU"
constexpr std::uint64_t kLightStream = 0x4C494748;     // "LIGH"
constexpr std::uint64_t kDefectStream = 0x44454643;    // "DEFC"

bool pose_step_ok(const SectionPose& a, const SectionPose& b, const Disturbances& d) {
  if (std::hypot(a.shift_x_px - b.shift_x_px, a.shift_y_px - b.shift_y_px) > d.max_shift_px) return false;
  if (std::fabs(a.rotation_deg - b.rotation_deg) > d.max_rotation_deg) return false;
  const double ratio = a.scale / b.scale;
  return ratio >= d.min_scale && ratio <= d.max_scale;
}

}  // namespace

const char* defect_name(DefectKind kind) {
  switch (kind) {
    case DefectKind::kTorn: return "torn";
    case DefectKind::kFold: return "fold";
    case DefectKind::kDust: return "dust";
    case DefectKind::kBubble: return "bubble";
  }
  return "unknown";
}

Affine2 SectionConditions::specimen_to_image(int width, int height) const {
  const double s = pose.scale / kPixelSizeUm;
  const double theta = pose.rotation_deg * kPi / 180.0;
  const double cx = 0.5 * (width - 1) + pose.shift_x_px;
  const double cy = 0.5 * (height - 1) + pose.shift_y_px;
  return Affine2::similarity(s, theta, cx, cy);
}

SectionPlanner::SectionPlanner(std::uint64_t seed, const Disturbances& d, int width, int height)
    : seed_(seed), disturbances_(d), width_(width), height_(height) {}

SectionConditions SectionPlanner::at(int slide) {
  const std::lock_guard<std::mutex> lock(mutex_);
  while (static_cast<int>(drawn_.size()) <= slide) {
    const int next = static_cast<int>(drawn_.size());
    drawn_.push_back(draw(next, drawn_.empty() ? nullptr : &drawn_.back()));
  }
  return drawn_[static_cast<std::size_t>(slide)];
}

SectionPose SectionPlanner::draw_pose(int slide, const SectionPose* previous) const {
  const Disturbances& d = disturbances_;
  if (!d.motion) return {};
  Rng rng(stream_seed(seed_, kPoseStream, static_cast<std::uint64_t>(slide)));
  // Uniform within the absolute limits, redrawn until the step from the
  // previous slide is within the same limits too.
  for (int attempt = 0; attempt < 200; ++attempt) {
    SectionPose p;
    const double r = d.max_shift_px * std::sqrt(rng.uniform());
    const double a = rng.uniform(0, 2 * kPi);
    p.shift_x_px = r * std::cos(a);
    p.shift_y_px = r * std::sin(a);
    p.rotation_deg = rng.uniform(-d.max_rotation_deg, d.max_rotation_deg);
    p.scale = rng.uniform(d.min_scale, d.max_scale);
    if (previous == nullptr || pose_step_ok(p, *previous, d)) return p;
  }
  return *previous;
}

std::vector<Defect> SectionPlanner::draw_defects(int slide) const {
  const Disturbances& d = disturbances_;
  std::vector<Defect> out;
  if (!d.defects) return out;
  Rng rng(stream_seed(seed_, kDefectStream, static_cast<std::uint64_t>(slide)));
  auto place = [&](DefectKind kind, double r_min, double r_max) {
    Defect f;
    f.kind = kind;
    f.cx = rng.uniform(0, width_ - 1);
    f.cy = rng.uniform(0, height_ - 1);
    f.radius = rng.uniform(r_min, r_max);
    f.angle_rad = rng.uniform(0, kPi);
    f.shape_seed = rng.next();
    out.push_back(f);
  };
  // Draw every chance in a fixed order so that changing one rate does not
  // reshuffle the others.
  const bool torn = rng.chance(d.torn_rate);
  const bool fold = rng.chance(d.fold_rate);
  const bool dust = rng.chance(d.dust_rate);
  const bool bubble = rng.chance(d.bubble_rate);
  if (torn) place(DefectKind::kTorn, 60, 200);
  if (fold) place(DefectKind::kFold, 10, 30);
  if (dust) {
    const int specks = rng.uniform_int(1, 3);
    for (int i = 0; i < specks; ++i) place(DefectKind::kDust, 3, 10);
  }
  if (bubble) place(DefectKind::kBubble, 30, 120);
  return out;
}

SectionConditions SectionPlanner::draw(int slide, const SectionConditions* previous) const {
  const Disturbances& d = disturbances_;
  SectionConditions c;
  c.slide = slide;
  if (previous != nullptr) {
    Rng seq(stream_seed(seed_, kSequenceStream, static_cast<std::uint64_t>(slide)));
    const bool missing = seq.chance(d.defects ? d.missing_rate : 0.0);
    const bool repeated = !missing && seq.chance(d.defects ? d.repeated_rate : 0.0);
    c.physical = previous->physical + (repeated ? 0 : missing ? 2 : 1);
    c.repeated = repeated;
    c.skipped_one = missing;
  }
  c.z_um = c.physical * kSectionThicknessUm;
  c.pose = draw_pose(slide, previous == nullptr ? nullptr : &previous->pose);
  if (c.repeated) c.pose = previous->pose;  // the very same slide again

  Rng light(stream_seed(seed_, kLightStream, static_cast<std::uint64_t>(slide)));
  const double gain = light.uniform(-1, 1);
  const double stain = light.uniform(-1, 1);
  const double wb[3] = {light.uniform(-1, 1), light.uniform(-1, 1), light.uniform(-1, 1)};
  const double blur = light.uniform();
  if (d.illumination) c.illumination_gain = 1.0 + d.illumination_range * gain;
  if (d.stain) c.stain_intensity = 1.0 + d.stain_range * stain;
  if (d.white_balance)
    for (int k = 0; k < 3; ++k) c.white_balance[k] = 1.0 + d.white_balance_range * wb[k];
  if (d.defocus) c.defocus_sigma_px = d.min_defocus_px + (d.max_defocus_px - d.min_defocus_px) * blur;
  if (d.vignetting) c.vignetting_corner_loss = d.vignetting_corner_loss;
  c.defects = draw_defects(slide);
  return c;
}

}  // namespace wood3d::sim
