// SPDX-License-Identifier: AGPL-3.0-or-later
// Registration on pairs of simulated sections with known transforms.

#include "wood3d/pipeline/registration.h"

#include <gtest/gtest.h>

#include <cmath>

#include "wood3d/pipeline/colour.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/threshold.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::pipeline {
namespace {

constexpr int kW = 1280, kH = 1024;

struct Shot {
  cv::Mat image;  // registration image
  Affine2 specimen_to_image;
};

Shot shoot(const sim::Specimen& specimen, sim::SectionPose pose, double z_um, std::uint64_t noise_seed) {
  sim::SectionConditions c;
  c.pose = pose;
  c.z_um = z_um;
  c.defocus_sigma_px = 0.8;
  c.vignetting_corner_loss = 0.15;
  sim::RenderedSection r;
  sim::RenderOptions o;
  o.noise_seed = noise_seed;
  sim::SectionRenderer(specimen).render(c, hal::CameraSettings{}, o, &r);
  ColourNormaliser colour(ColourMode::kStainDensity, 0.6);
  const DensityImage d = colour.apply(as_mat(r.rgb));
  Thresholder t(ThresholdConfig{});
  const cv::Mat mask = t.apply(d.density, d.wall_od).mask;
  return {registration_image(mask, true), r.specimen_to_image};
}

double corner_error(const Affine2& estimated, const Affine2& truth) {
  return mean_corner_distance(estimated, truth, kW, kH);
}

TEST(Registration, RecoversKnownSimilarityTransformsToASmallFractionOfAPixel) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 7);
  const Shot fixed = shoot(*spruce, {}, 0, 1);
  const RegistrationTemplate tpl(fixed.image, MotionModel::kSimilarity);
  const sim::SectionPose poses[] = {{60, -75, 2.5, 1.015}, {-95, 20, -3.0, 0.985}, {10, 5, 0.4, 1.0}};
  for (const sim::SectionPose& p : poses) {
    const Shot moving = shoot(*spruce, p, 15, 2);
    const Registration r = tpl.align(moving.image);
    const Affine2 truth = fixed.specimen_to_image * moving.specimen_to_image.inverse();
    EXPECT_LT(corner_error(r.moving_to_fixed, truth), 0.3) << "pose " << p.shift_x_px << "," << p.shift_y_px;
    EXPECT_GT(r.confidence, 0.6);
  }
}

// The trap: tracheids repeat about every 85 px (40 µm). Shifted by 0.55 of
// that period and turned by 2 degrees, a local optimiser from the identity
// finds the neighbouring cell; the coarse search must not.
// A section compressed by the knife (7 % along a direction 23 degrees off
// the x axis) on top of its pose: affine. With the scales swept, the coarse
// search starts near it and the refinement lands on it (without, on this
// section, 44 px off: a lattice alias).
TEST(Registration, AScaleSweepFindsASectionCompressedAcrossTheCut) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 7);
  const Shot fixed = shoot(*spruce, {}, 0, 1);
  const RegistrationTemplate tpl(fixed.image, MotionModel::kAffine);
  sim::SectionConditions c;
  c.pose = {70, -40, 1.5, 1.0};
  c.z_um = 15;
  c.defocus_sigma_px = 0.8;
  c.distortion.compression = 0.07;
  c.distortion.knife_angle_rad = 0.4;
  sim::RenderedSection r;
  sim::RenderOptions o;
  o.noise_seed = 2;
  sim::SectionRenderer(*spruce).render(c, hal::CameraSettings{}, o, &r);
  ColourNormaliser colour(ColourMode::kStainDensity, 0.6);
  const DensityImage d = colour.apply(as_mat(r.rgb));
  const cv::Mat moving = registration_image(Thresholder(ThresholdConfig{}).apply(d.density, d.wall_od).mask, true);
  RegistrationLimits limits;
  limits.scales = {0.94, 0.97, 1.0, 1.03, 1.06};
  const Registration found = tpl.align(moving, limits);
  // The truth: section pixel -> block -> the plain section's pixel, at the corners.
  const sim::SectionConditions plain;
  double error = 0;
  for (const Point2 p : {Point2{0, 0}, Point2{kW - 1.0, 0}, Point2{0, kH - 1.0}, Point2{kW - 1.0, kH - 1.0}}) {
    const Point2 t = plain.block_to_image(c.image_to_block(p, kW, kH), kW, kH);
    const Point2 e = found.moving_to_fixed.apply(p);
    error += std::hypot(e.x - t.x, e.y - t.y) / 4;
  }
  EXPECT_LT(error, 0.5) << "mean corner error, px";
  EXPECT_GT(found.confidence, 0.5);
}

TEST(Registration, IsNotFooledByTheNearPeriodicLattice) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 3);
  const Shot fixed = shoot(*spruce, {}, 0, 1);
  const RegistrationTemplate tpl(fixed.image, MotionModel::kSimilarity);
  const double period_px = 40.0 / sim::kPixelSizeUm;  // 85 px
  const Shot moving = shoot(*spruce, {0.55 * period_px, 0.55 * period_px * 0.3, 2.0, 1.0}, 15, 3);
  const Affine2 truth = fixed.specimen_to_image * moving.specimen_to_image.inverse();
  const Registration r = tpl.align(moving.image);
  EXPECT_LT(corner_error(r.moving_to_fixed, truth), 0.3);
  // ... whereas refinement alone, started at the identity, is not enough.
  const Registration local = tpl.refine(moving.image, Affine2::identity());
  EXPECT_GT(corner_error(local.moving_to_fixed, truth), 5.0);
}

TEST(Registration, ConfidenceDropsOnUnrelatedImages) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 1);
  const auto other = sim::make_specimen(sim::Species::kSpruce, 99);
  const auto walnut = sim::make_specimen(sim::Species::kWalnut, 1);
  const Shot fixed = shoot(*spruce, {}, 0, 1);
  const RegistrationTemplate tpl(fixed.image, MotionModel::kSimilarity);
  const double related = tpl.align(shoot(*spruce, {30, 30, 1, 1}, 15, 2).image).confidence;
  const double unrelated_spruce = tpl.align(shoot(*other, {}, 0, 2).image).confidence;
  const double unrelated_walnut = tpl.align(shoot(*walnut, {}, 0, 2).image).confidence;
  EXPECT_GT(related, 0.7);
  EXPECT_LT(unrelated_spruce, 0.35);
  EXPECT_LT(unrelated_walnut, 0.35);
}

}  // namespace
}  // namespace wood3d::pipeline
