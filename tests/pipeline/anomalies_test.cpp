// SPDX-License-Identifier: AGPL-3.0-or-later
// The anomaly detector on simulated sections with every acquisition
// disturbance on (motion, light, stain, white balance, vignetting, noise,
// defocus) and one defect placed by hand: what it finds, where, and that a
// clean section gives nothing.

#include "wood3d/pipeline/anomalies.h"

#include <gtest/gtest.h>

#include <cmath>

#include "wood3d/pipeline/colour.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/section_pipeline.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::pipeline {
namespace {

constexpr int kW = 1280, kH = 1024;

sim::SectionConditions disturbed(std::uint64_t seed, int slide) {
  sim::Disturbances d;
  d.distortion = false;  // rigid sections: the affine truth is exact (distorted stacks: section_pipeline_test.cpp)
  d.defects = false;
  return sim::SectionPlanner(seed, d, kW, kH).at(slide);
}

sim::Defect defect(sim::DefectKind kind, double cx, double cy, double radius, double angle = 0) {
  sim::Defect f;
  f.kind = kind;
  f.cx = cx;
  f.cy = cy;
  f.radius = radius;
  f.angle_rad = angle;
  f.shape_seed = 7;
  return f;
}

std::vector<Anomaly> inspect(const sim::Specimen& specimen, const sim::SectionConditions& c) {
  sim::RenderedSection shot;
  sim::RenderOptions o;
  o.noise_seed = 100 + static_cast<std::uint64_t>(c.slide);
  sim::SectionRenderer(specimen).render(c, hal::CameraSettings{}, o, &shot);
  ColourNormaliser colour(ColourMode::kStainDensity, 0.6);
  const DensityImage density = colour.apply(as_mat(shot.rgb));
  return AnomalyDetector().find(as_mat(shot.rgb), density.log_background, colour.stain_vector(), 0.6);
}

bool contains(const cv::Rect& r, double x, double y, int margin) {
  return x >= r.x - margin && x <= r.x + r.width + margin && y >= r.y - margin && y <= r.y + r.height + margin;
}

TEST(AnomalyDetector, FindsNothingOnCleanSectionsOfEitherSpecies) {
  for (const sim::Species species : {sim::Species::kSpruce, sim::Species::kWalnut}) {
    const auto specimen = sim::make_specimen(species, 3);
    for (int slide = 0; slide < 4; ++slide) {
      const std::vector<Anomaly> found = inspect(*specimen, disturbed(3, slide));
      EXPECT_TRUE(found.empty()) << sim::species_name(species) << " slide " << slide << ": "
                                 << AnomalyDetector::describe(found);
    }
  }
}

TEST(AnomalyDetector, ABubbleIsASeriousOpaqueRingAroundItsCentre) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 3);
  sim::SectionConditions c = disturbed(3, 1);
  c.defects = {defect(sim::DefectKind::kBubble, 600, 500, 60)};
  const std::vector<Anomaly> found = inspect(*spruce, c);
  ASSERT_EQ(found.size(), 1u) << AnomalyDetector::describe(found);
  const Anomaly& a = found.front();
  EXPECT_EQ(a.kind, AnomalyKind::kOpaque);
  EXPECT_TRUE(a.serious);
  // The ring's dark middle lies at about the radius: its box is ~2r wide,
  // centred on the bubble.
  EXPECT_NEAR(a.box.x + a.box.width / 2.0, 600, 6);
  EXPECT_NEAR(a.box.y + a.box.height / 2.0, 500, 6);
  EXPECT_NEAR(a.box.width, 120, 15);
  EXPECT_NEAR(a.box.height, 120, 15);
}

TEST(AnomalyDetector, DustIsReportedWhereItIsButDoesNotDoubtTheSection) {
  const auto walnut = sim::make_specimen(sim::Species::kWalnut, 3);
  sim::SectionConditions c = disturbed(3, 2);
  c.defects = {defect(sim::DefectKind::kDust, 300, 700, 7)};
  const std::vector<Anomaly> found = inspect(*walnut, c);
  ASSERT_EQ(found.size(), 1u) << AnomalyDetector::describe(found);
  EXPECT_EQ(found[0].kind, AnomalyKind::kOpaque);
  EXPECT_FALSE(found[0].serious);
  EXPECT_TRUE(contains(found[0].box, 300, 700, 2));
  EXPECT_GT(found[0].area_px, 60);
  EXPECT_LT(found[0].area_px, 400);
}

TEST(AnomalyDetector, AFoldIsASeriousDoubleLayerAlongItsBand) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 3);
  sim::SectionConditions c = disturbed(3, 3);
  c.defects = {defect(sim::DefectKind::kFold, 640, 512, 20, 0.3)};
  const std::vector<Anomaly> found = inspect(*spruce, c);
  ASSERT_EQ(found.size(), 1u) << AnomalyDetector::describe(found);
  const Anomaly& a = found.front();
  EXPECT_EQ(a.kind, AnomalyKind::kDoubleLayer);
  EXPECT_TRUE(a.serious);
  EXPECT_GT(a.parts, 3);  // one piece wherever a wall of the flap lies over a wall
  // The band runs across the image at 0.3 rad through the centre: the box
  // spans most of the width and the rise of the band over it.
  EXPECT_GT(a.box.width, 900);
  EXPECT_TRUE(contains(a.box, 640, 512, 0));
  EXPECT_LT(a.box.height, 0.45 * kW);
}

// A fold whose band only crosses the image's corner: too little double layer
// for the area rule, but several separate wall-over-wall pieces. (Of such
// corner folds some show only one or two pieces and stay below the rule.)
TEST(AnomalyDetector, AFoldInACornerIsSeriousByItsPieces) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 4);
  sim::SectionConditions c = disturbed(4, 3);
  c.defects = {defect(sim::DefectKind::kFold, 1190, 950, 14, 2.0)};
  const std::vector<Anomaly> found = inspect(*spruce, c);
  ASSERT_EQ(found.size(), 1u) << AnomalyDetector::describe(found);
  const Anomaly& a = found.front();
  EXPECT_EQ(a.kind, AnomalyKind::kDoubleLayer);
  EXPECT_GE(a.parts, 3) << AnomalyDetector::describe(found);
  EXPECT_LT(a.area_px, AnomalyConfig{}.large_double_layer_px) << AnomalyDetector::describe(found);
  EXPECT_TRUE(a.serious);
  EXPECT_GT(a.box.x, kW / 2);
  EXPECT_GT(a.box.y, kH / 2);
}

TEST(SectionPipeline, FlagsABubbleAndTheNextSectionStillRegisters) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 5);
  PipelineConfig config;
  config.keep_registered_rgb = false;
  SectionPipeline pipe(config);
  const Affine2 ref = disturbed(5, 0).specimen_to_image(kW, kH);
  for (int k = 0; k < 3; ++k) {
    sim::SectionConditions c = disturbed(5, k);
    if (k == 1) c.defects = {defect(sim::DefectKind::kBubble, 500, 400, 80)};
    sim::RenderedSection shot;
    sim::RenderOptions o;
    o.noise_seed = 50 + static_cast<std::uint64_t>(k);
    sim::SectionRenderer(*spruce).render(c, hal::CameraSettings{}, o, &shot);
    const Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    const double err = mean_corner_distance(r->to_reference, ref * shot.specimen_to_image.inverse(), kW, kH);
    EXPECT_LT(err, 0.5) << "section " << k;
    if (k == 1) {
      EXPECT_EQ(r->verdict, Verdict::kLowConfidence);
      EXPECT_NE(r->note.find("opaque"), std::string::npos) << r->note;
    } else {
      EXPECT_EQ(r->verdict, Verdict::kOk) << k << " " << r->note;
    }
  }
}

}  // namespace
}  // namespace wood3d::pipeline

