// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/section_plan.h"

#include <algorithm>
#include <cmath>

#include "wood3d/sim/random.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::sim {
namespace {

constexpr double kPi = 3.141592653589793;
// Independent random streams, one per purpose, so that switching one
// disturbance off leaves every other draw unchanged.
constexpr std::uint64_t kPoseStream = 0x504F5345;     // "POSE"
constexpr std::uint64_t kSequenceStream = 0x53455155;  // "SEQU"
constexpr std::uint64_t kLightStream = 0x4C494748;     // "LIGH"
constexpr std::uint64_t kDefectStream = 0x44454643;    // "DEFC"
constexpr std::uint64_t kKnifeStream = 0x4B4E4946;     // "KNIF": one per session
constexpr std::uint64_t kDistortionStream = 0x44495354;  // "DIST"

double min_jacobian(const SectionDistortion& d) {
  double lowest = 1e9;
  for (double y = -kSpecimenHalfExtentUm; y <= kSpecimenHalfExtentUm; y += 8)
    for (double x = -kSpecimenHalfExtentUm; x <= kSpecimenHalfExtentUm; x += 8)
      lowest = std::min(lowest, d.jacobian({x, y}).det());
  return lowest;
}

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

Point2 SectionConditions::image_to_block(Point2 p, int width, int height) const {
  const Point2 q = specimen_to_image(width, height).inverse().apply(p);
  return distortion.active() ? distortion.to_block(q) : q;
}

Point2 SectionConditions::block_to_image(Point2 b, int width, int height) const {
  return specimen_to_image(width, height).apply(distortion.active() ? distortion.to_mounted(b) : b);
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

// Drawn in a fixed order, whatever the section's defects, so that a tear
// elsewhere does not reshuffle the waves.
SectionDistortion SectionPlanner::draw_distortion(int slide, const SectionConditions& c) const {
  const Disturbances& d = disturbances_;
  SectionDistortion out;
  if (!d.distortion) return out;
  constexpr double um = kPixelSizeUm;  // the section's own scale: µm per pixel
  out.knife_angle_rad = Rng(stream_seed(seed_, kKnifeStream)).uniform(0, kPi);
  Rng rng(stream_seed(seed_, kDistortionStream, static_cast<std::uint64_t>(slide)));
  out.compression = rng.uniform(0, d.max_compression);
  double amplitude_sum = 0;
  for (int i = 0; i < d.waves; ++i) {
    const double lambda_px = d.min_wavelength_px * std::pow(d.max_wavelength_px / d.min_wavelength_px, rng.uniform());
    const double amp_um = um * rng.uniform(0.3, 1.0) *
                          std::min(d.max_wave_amplitude_px, d.wave_amplitude_per_wavelength * lambda_px);
    const double along = rng.uniform(0, 2 * kPi), towards = rng.uniform(0, 2 * kPi);
    const double k = 2 * kPi / (lambda_px * um);
    out.waves.push_back({amp_um * std::cos(towards), amp_um * std::sin(towards), k * std::cos(along),
                         k * std::sin(along), rng.uniform(0, 2 * kPi)});
    amplitude_sum += amp_um / um;
  }
  if (amplitude_sum > d.max_wave_amplitude_px)  // the waves together stay within the largest amplitude
    for (Wave& w : out.waves) w.ax_um *= d.max_wave_amplitude_px / amplitude_sum, w.ay_um *= d.max_wave_amplitude_px / amplitude_sum;
  const bool wrinkled = rng.chance(d.wrinkle_rate);
  const double wx = rng.uniform(-0.5, 0.5) * width_ * um, wy = rng.uniform(-0.5, 0.5) * height_ * um;
  const double normal = rng.uniform(0, kPi), width_px = rng.uniform(40, 120), amp_px = rng.uniform(1, d.max_wrinkle_amplitude_px);
  if (wrinkled) out.wrinkles.push_back({wx, wy, std::cos(normal), std::sin(normal), width_px * um, amp_px * um});
  const double pull = rng.uniform(0.04, 0.1);  // b / R of the stretch around a tear: at most 10 % strain
  const Affine2 to_section = c.specimen_to_image(width_, height_).inverse();
  for (const Defect& f : c.defects)
    if (f.kind == DefectKind::kTorn) {
      const Point2 centre = to_section.apply({f.cx, f.cy});
      const double radius_um = 2 * f.radius * um;
      out.stretches.push_back({centre.x, centre.y, radius_um, pull * radius_um});
    }
  // Waves and wrinkles together could fold the section where they add up
  // steeply: scaled down until the map is comfortably invertible.
  for (int i = 0; i < 20 && min_jacobian(out) < kMinJacobian; ++i) {
    for (Wave& w : out.waves) w.ax_um *= 0.8, w.ay_um *= 0.8;
    for (Wrinkle& w : out.wrinkles) w.amp_um *= 0.8;
  }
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
  c.distortion = c.repeated ? previous->distortion : draw_distortion(slide, c);
  return c;
}

}  // namespace wood3d::sim
