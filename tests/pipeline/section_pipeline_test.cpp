// SPDX-License-Identifier: AGPL-3.0-or-later
// The whole incremental pipeline on a short simulated stack, against the
// simulator's ground truth; and the colour stage under light and stain drift.

#include "wood3d/pipeline/section_pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "wood3d/pipeline/colour.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/lumens.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/sim/section_renderer.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::pipeline {
namespace {

constexpr int kW = 1280, kH = 1024;

sim::RenderedSection render(const sim::Specimen& s, const sim::SectionConditions& c, std::uint64_t noise) {
  sim::RenderedSection r;
  sim::RenderOptions o;
  o.noise_seed = noise;
  sim::SectionRenderer(s).render(c, hal::CameraSettings{}, o, &r);
  return r;
}

// Rigid sections (the affine truth is exact; the distorted stack is a test of
// its own) without defects (they have their own evaluation, bench/eval_pipeline).
sim::Disturbances rigid_without_defects() {
  sim::Disturbances d;
  d.distortion = false;
  d.defects = false;
  return d;
}

// The pipeline's configuration where no test reads the registered RGB.
PipelineConfig masks_only() {
  PipelineConfig config;
  config.keep_registered_rgb = false;
  return config;
}

TEST(SectionPipeline, RegistersAndSegmentsAShortDisturbedStack) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 4);
  sim::SectionPlanner planner(4, rigid_without_defects(), kW, kH);
  SectionPipeline pipe(masks_only());
  const Affine2 ref = planner.at(0).specimen_to_image(kW, kH);
  for (int k = 0; k < 6; ++k) {
    const sim::SectionConditions c = planner.at(k);
    const sim::RenderedSection shot = render(*spruce, c, 10 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    EXPECT_EQ(r->verdict, Verdict::kOk) << k << " " << r->note;
    const Affine2 truth = ref * shot.specimen_to_image.inverse();
    const double err = mean_corner_distance(r->to_reference, truth, kW, kH);
    EXPECT_LT(err, 0.5) << "section " << k;
    ASSERT_EQ(r->mask.size(), cv::Size(kW, kH));
    EXPECT_GT(r->porosity, 0.4);
    EXPECT_LT(r->porosity, 0.75);
    if (k > 0) {
      EXPECT_GT(r->continuity_registered, r->continuity_unregistered + 0.2);
    }
  }
  ASSERT_NE(pipe.volume(), nullptr);
  EXPECT_EQ(pipe.volume()->depth(), 6);
  EXPECT_DOUBLE_EQ(pipe.volume()->spacing().z_um, 15.0);
}

// The whole map's residual of a section on a 32 px grid of reference
// pixels: where it takes each from in the section's image, less where the
// truth through the block says (NaN where the image does not show it).
std::vector<Point2> whole_map_residuals(const SectionResult& r, const sim::SectionConditions& frame,
                                        const sim::SectionConditions& c) {
  std::vector<Point2> residuals;
  const Affine2 back = r.to_reference.inverse();
  for (int y = 16; y < kH; y += 32)
    for (int x = 16; x < kW; x += 32) {
      const Point2 t = c.block_to_image(frame.image_to_block({double(x), double(y)}, kW, kH), kW, kH);
      const Point2 v = r.field.at({double(x), double(y)});
      const Point2 e = back.apply({x + v.x, y + v.y});
      const bool shown = t.x >= 2 && t.y >= 2 && t.x <= kW - 3 && t.y <= kH - 3;
      residuals.push_back(shown ? Point2{e.x - t.x, e.y - t.y} : Point2{NAN, NAN});
    }
  return residuals;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 1e9 : v[v.size() / 2];
}

// Every section of a stack distorted on its own is brought into one shape,
// and that shape is the stack's mean, near the block's own, rather than
// section 0's distortion carried through the stack.
TEST(SectionPipeline, RegistersADistortedStackIntoOneShapeNearTheBlocksOwn) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 6);
  sim::Disturbances d;  // the sections compressed, wavy and wrinkled
  d.defects = false;
  sim::SectionPlanner planner(6, d, kW, kH);
  PipelineConfig config = masks_only();
  config.keep_lumen_labels = false;
  PipelineConfig affine_only = config;
  affine_only.elastic.mode = Deformation::kNone;
  SectionPipeline pipe(config), plain(affine_only);
  // The truth's frame: section 0's pose and compression, not its waves.
  sim::SectionConditions frame = planner.at(0);
  frame.distortion.waves.clear();
  frame.distortion.wrinkles.clear();
  frame.distortion.stretches.clear();
  constexpr int kSections = 30, kSettled = 12;
  std::vector<std::vector<Point2>> residuals;
  double affine_worst = 0;
  for (int k = 0; k < kSections; ++k) {
    const sim::SectionConditions c = planner.at(k);
    const sim::RenderedSection shot = render(*spruce, c, 30 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok());
    residuals.push_back(whole_map_residuals(*r, frame, c));
    if (k == 0) continue;
    EXPECT_EQ(r->verdict, Verdict::kOk) << k << " " << r->note;
    EXPECT_GT(r->confidence, 0.7) << "section " << k << ": measured after the elastic stage";
    ASSERT_FALSE(r->field.empty());
    EXPECT_GT(r->field_stats.min_jacobian, 0.5);
    if (k < 6) {
      Result<SectionResult> a = plain.push(as_mat(shot.rgb), "s" + std::to_string(k));
      ASSERT_TRUE(a.is_ok());
      std::vector<double> errors;
      for (const Point2& q : whole_map_residuals(*a, frame, c))
        if (!std::isnan(q.x)) errors.push_back(std::hypot(q.x, q.y));
      affine_worst = std::max(affine_worst, a->verdict == Verdict::kFailed ? 1e9 : median(errors));
    }
  }
  EXPECT_GT(affine_worst, 2.0) << "the affine map alone cannot follow these sections";
  // The stack's shape: the mean residual of the settled sections per point.
  const std::size_t points = residuals[0].size();
  std::vector<Point2> shape(points, Point2{0, 0});
  std::vector<int> counts(points, 0);
  for (int k = kSettled; k < kSections; ++k)
    for (std::size_t g = 0; g < points; ++g)
      if (const Point2 q = residuals[static_cast<std::size_t>(k)][g]; !std::isnan(q.x))
        shape[g].x += q.x, shape[g].y += q.y, ++counts[g];
  std::vector<double> beyond, shape_size, first_size;
  for (std::size_t g = 0; g < points; ++g) {
    if (counts[g] < kSections - kSettled - 2 || std::isnan(residuals[0][g].x)) continue;
    shape[g] = {shape[g].x / counts[g], shape[g].y / counts[g]};
    shape_size.push_back(std::hypot(shape[g].x, shape[g].y));
    first_size.push_back(std::hypot(residuals[0][g].x, residuals[0][g].y));  // section 0's own distortion
    for (int k = kSettled; k < kSections; ++k)
      if (const Point2 q = residuals[static_cast<std::size_t>(k)][g]; !std::isnan(q.x))
        beyond.push_back(std::hypot(q.x - shape[g].x, q.y - shape[g].y));
  }
  ASSERT_GT(shape_size.size(), 500u);
  EXPECT_LT(median(beyond), 0.6) << "each settled section, against the stack's shape";
  EXPECT_GT(median(first_size), 2.0) << "section 0 is distorted by several pixels itself";
  EXPECT_LT(median(shape_size), 0.5 * median(first_size)) << "the stack keeps its mean shape, not section 0's";
}

// An undistorted stack: where the affine alone matches and the field
// explains little more (the fits' noise, the anatomy's change along the
// fibre), the section keeps the window's shape; without that model
// selection the fields move the window and the stack drifts off the block.
TEST(SectionPipeline, AnUndistortedStackKeepsZeroFieldsAndTheAffinesAccuracy) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 6);
  sim::Disturbances d;
  d.defects = false;
  d.distortion = false;
  PipelineConfig config;
  config.keep_registered_rgb = false;
  config.keep_lumen_labels = false;
  sim::SectionPlanner planner(6, d, kW, kH);
  PipelineConfig always = config;
  always.elastic.min_field_gain = 0;
  SectionPipeline pipe(config), unselected(always);
  const sim::SectionConditions frame = planner.at(0);
  constexpr int kSections = 16;
  std::vector<double> selected_errors, unselected_errors;
  double largest_field = 0;
  for (int k = 0; k < kSections; ++k) {
    const sim::SectionConditions c = planner.at(k);
    const sim::RenderedSection shot = render(*spruce, c, 60 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    Result<SectionResult> u = unselected.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok() && u.is_ok());
    EXPECT_EQ(r->verdict, Verdict::kOk) << k << " " << r->note;
    if (k == 0) continue;
    EXPECT_LT(r->field_gain, 0.9) << "section " << k;
    largest_field = std::max(largest_field, r->field_stats.max_px);
    for (const Point2& q : whole_map_residuals(*r, frame, c))
      if (!std::isnan(q.x)) selected_errors.push_back(std::hypot(q.x, q.y));
    for (const Point2& q : whole_map_residuals(*u, frame, c))
      if (!std::isnan(q.x)) unselected_errors.push_back(std::hypot(q.x, q.y));
  }
  EXPECT_LT(largest_field, 1e-3) << "no section was given a field";
  EXPECT_LT(median(selected_errors), 0.15);
  EXPECT_GT(median(unselected_errors), median(selected_errors) + 0.05);
}

TEST(SectionPipeline, AFieldBeyondThePlausibleDistortionIsFlaggedWithItsReasonAndLeftAffine) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 6);
  sim::Disturbances d;
  d.defects = false;
  sim::SectionPlanner planner(6, d, kW, kH);
  PipelineConfig config = masks_only();
  config.elastic.max_displacement_px = 0.5;  // these sections are distorted by several pixels
  SectionPipeline pipe(config);
  for (int k = 0; k < 3; ++k) {
    const sim::RenderedSection shot = render(*spruce, planner.at(k), 30 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok());
    if (k == 0) continue;
    EXPECT_EQ(r->verdict, Verdict::kLowConfidence) << k;
    EXPECT_NE(r->note.find("beyond the affine (plausible: up to 0.5)"), std::string::npos) << r->note;
    EXPECT_TRUE(r->field.empty()) << "left affine";
  }
}

// Each motion model on a stack whose slides move only as that model can:
// the registration error against the exact affine truth, the elastic stage
// off (the affine stage alone is under test).
struct MotionCase {
  MotionModel model;
  double max_rotation_deg;
  double min_scale, max_scale;
  bool representable = true;  // then every section must be ok
};

double worst_affine_error(const MotionCase& m) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 8);
  sim::Disturbances d;
  d.distortion = d.defects = false;
  d.max_rotation_deg = m.max_rotation_deg;
  d.min_scale = m.min_scale, d.max_scale = m.max_scale;
  sim::SectionPlanner planner(8, d, kW, kH);
  PipelineConfig config = masks_only();
  config.motion = m.model;
  config.elastic.mode = Deformation::kNone;
  SectionPipeline pipe(config);
  const Affine2 ref = planner.at(0).specimen_to_image(kW, kH);
  double worst = 0;
  for (int k = 0; k < 5; ++k) {
    const sim::RenderedSection shot = render(*spruce, planner.at(k), 50 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    if (!r.is_ok()) return 1e9;
    if (m.representable) {
      EXPECT_EQ(r->verdict, Verdict::kOk) << motion_model_name(m.model) << " section " << k << ": " << r->note;
    }
    worst = std::max(worst, mean_corner_distance(r->to_reference, ref * shot.specimen_to_image.inverse(), kW, kH));
  }
  return worst;
}

TEST(SectionPipeline, EachMotionModelRegistersTheMotionItCanRepresent) {
  EXPECT_LT(worst_affine_error({MotionModel::kTranslation, 0.0, 1.0, 1.0}), 0.3);
  EXPECT_LT(worst_affine_error({MotionModel::kRigid, 3.0, 1.0, 1.0}), 0.3);
  EXPECT_LT(worst_affine_error({MotionModel::kSimilarity, 3.0, 0.98, 1.02}), 0.4);
  EXPECT_LT(worst_affine_error({MotionModel::kAffine, 3.0, 0.98, 1.02}), 0.4);
  // And one that cannot: translation alone on rotated slides is off by pixels.
  EXPECT_GT(worst_affine_error({MotionModel::kTranslation, 3.0, 1.0, 1.0, false}), 2.0);
}

TEST(SectionPipeline, SauvolaSegmentsAStackAgainstTheTruth) {
  const auto walnut = sim::make_specimen(sim::Species::kWalnut, 3);
  sim::Disturbances d;
  d.distortion = d.defects = false;
  sim::SectionPlanner planner(3, d, kW, kH);
  PipelineConfig config = masks_only();
  config.threshold.method = ThresholdMethod::kSauvola;
  SectionPipeline pipe(config);
  for (int k = 0; k < 3; ++k) {
    const sim::SectionConditions c = planner.at(k);
    const sim::RenderedSection shot = render(*walnut, c, 70 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    EXPECT_EQ(r->verdict, Verdict::kOk) << k << " " << r->note;
    // Dice of the wall against the truth, in the section's own frame for section 0 (the reference).
    if (k != 0) continue;
    const cv::Mat truth = as_mat(shot.labels) > 0, found = r->mask > 0;
    const double both = cv::countNonZero(truth & found), sum = cv::countNonZero(truth) + cv::countNonZero(found);
    EXPECT_GT(2 * both / sum, 0.9) << "Sauvola's wall against the true labels";
    EXPECT_GT(r->porosity, 0.3);
    EXPECT_LT(r->porosity, 0.7);
  }
}

// The same slide imaged twice (new camera noise, new lamp gain, no motion):
// flagged, and the section after it is matched against the one before it.
// A camera that never moves (unmoved_px = 0) does not flag it.
TEST(SectionPipeline, FlagsTheSameSlideImagedAgain) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 4);
  sim::SectionPlanner planner(4, rigid_without_defects(), kW, kH);
  sim::SectionConditions again = planner.at(1);
  again.illumination_gain *= 1.05;
  const sim::RenderedSection shots[4] = {render(*spruce, planner.at(0), 1), render(*spruce, planner.at(1), 2),
                                         render(*spruce, again, 3), render(*spruce, planner.at(2), 4)};
  for (const double unmoved : {0.3, 0.0}) {
    PipelineConfig config = masks_only();
    config.unmoved_px = unmoved;
    SectionPipeline pipe(config);
    std::vector<Verdict> verdicts;
    for (int k = 0; k < 4; ++k) {
      Result<SectionResult> r = pipe.push(as_mat(shots[k].rgb), "s" + std::to_string(k));
      ASSERT_TRUE(r.is_ok()) << r.status().to_string();
      verdicts.push_back(r->verdict);
      if (k == 2 && unmoved > 0) {
        EXPECT_NE(r->note.find("same slide"), std::string::npos) << r->note;
      }
    }
    const Verdict second_time = unmoved > 0 ? Verdict::kLowConfidence : Verdict::kOk;
    EXPECT_EQ(verdicts, (std::vector<Verdict>{Verdict::kOk, Verdict::kOk, second_time, Verdict::kOk}));
  }
}

// The wall share of `mask` (255 = wall) inside a margin of 40 px.
double wall_share(const cv::Mat& mask) {
  const cv::Mat inner = mask(cv::Rect(40, 40, mask.cols - 80, mask.rows - 80));
  return static_cast<double>(cv::countNonZero(inner)) / static_cast<double>(inner.total());
}

// A lamp 25 % brighter clips the lumens at the sensor's white point: the
// section's own threshold thins the walls (a wall edge pixel mostly clear
// reads as clear as a lumen). The pipeline sees the clipping and matches
// the wall share of the section before; the walls come out as thick as the
// truth. Motion off, so that the truth is in the reference frame as drawn.
TEST(SectionPipeline, ASectionWithClippedLumensKeepsItsWallsThick) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 4);
  sim::Disturbances d = rigid_without_defects();
  d.motion = false;
  sim::SectionPlanner planner(4, d, kW, kH);
  PipelineConfig config = masks_only();
  config.unmoved_px = 0;  // nothing moves here
  SectionPipeline pipe(config);
  for (int k = 0; k < 4; ++k) {
    sim::SectionConditions c = planner.at(k);
    c.illumination_gain = k == 3 ? 1.25 : 1.0;
    const sim::RenderedSection shot = render(*spruce, c, 40 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    EXPECT_EQ(r->verdict, Verdict::kOk) << k << " " << r->note;
    const double error_points = 100 * (wall_share(r->mask) - wall_share(as_mat(shot.labels)));
    if (k < 3) {
      EXPECT_LT(r->saturated_share, 0.005) << k;
      EXPECT_FALSE(r->threshold_matched) << k;
    } else {
      EXPECT_GT(r->saturated_share, 0.1);
      EXPECT_TRUE(r->threshold_matched);
      EXPECT_LT(r->threshold, r->raw_threshold - 0.03);  // its own cut thins the walls
    }
    EXPECT_LT(std::fabs(error_points), 0.5) << "section " << k << " wall share off by " << error_points << " points";
  }
  // The same clipped section first, with nothing to match: its own cut.
  SectionPipeline alone(config);
  sim::SectionConditions c = planner.at(3);
  c.illumination_gain = 1.25;
  const sim::RenderedSection shot = render(*spruce, c, 43);
  Result<SectionResult> r = alone.push(as_mat(shot.rgb), "s3");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_FALSE(r->threshold_matched);
  EXPECT_LT(100 * (wall_share(r->mask) - wall_share(as_mat(shot.labels))), -0.8);
}

// A small tear (tissue gone over 70 px) runs several lumens of the previous
// section into one: flagged, while the sound sections around it are not.
TEST(SectionPipeline, FlagsASmallTearThatJoinsLumens) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 4);
  sim::SectionPlanner planner(4, rigid_without_defects(), kW, kH);
  SectionPipeline pipe(masks_only());
  for (int k = 0; k < 4; ++k) {
    sim::SectionConditions c = planner.at(k);
    if (k == 2) c.defects.push_back(sim::Defect{sim::DefectKind::kTorn, 500, 600, 70, 0.4, 9});
    const sim::RenderedSection shot = render(*spruce, c, 20 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    if (k == 2) {
      EXPECT_EQ(r->verdict, Verdict::kLowConfidence);
      EXPECT_NE(r->note.find("lumens of the previous section run into one"), std::string::npos) << r->note;
    } else {
      EXPECT_EQ(r->verdict, Verdict::kOk) << k << " " << r->note;
    }
  }
}

// Sections placed so that the top strip of sections 1-3 lies above the
// reference frame (section 0's field of view): section 2's image starts
// 60 px above it, section 1's 90 px, so section 1 shows what section 2 shows
// there. A tear at section 2's top edge when `torn`.
std::vector<SectionResult> push_with_edge_tear(bool torn) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 4);
  sim::SectionPlanner planner(4, rigid_without_defects(), kW, kH);
  SectionPipeline pipe(masks_only());
  const double shift_y[4] = {0, 90, 60, 75};
  std::vector<SectionResult> out;
  for (int k = 0; k < 4; ++k) {
    sim::SectionConditions c = planner.at(k);
    c.pose.shift_y_px = planner.at(0).pose.shift_y_px + shift_y[k];
    // Radius 61 px, centred 4 px below the edge: half of it is in the image,
    // and all but a few rows of that half lie outside the reference frame.
    if (torn && k == 2) c.defects.push_back(sim::Defect{sim::DefectKind::kTorn, 500, 4, 61, 0.4, 9});
    const sim::RenderedSection shot = render(*spruce, c, 30 + static_cast<std::uint64_t>(k));
    Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "s" + std::to_string(k));
    EXPECT_TRUE(r.is_ok()) << r.status().to_string();
    if (!r.is_ok()) break;
    out.push_back(std::move(*r));
  }
  return out;
}

// A tear cut in half by the image's top edge, almost all of it outside the
// reference frame, still runs the previous section's lumens into one: the
// tear test compares the sections as captured.
TEST(SectionPipeline, FlagsATearCutByTheImageEdge) {
  const std::vector<SectionResult> r = push_with_edge_tear(true);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[2].verdict, Verdict::kLowConfidence);
  EXPECT_NE(r[2].note.find("lumens of the previous section run into one"), std::string::npos) << r[2].note;
  for (const int k : {0, 1, 3}) EXPECT_EQ(r[static_cast<std::size_t>(k)].verdict, Verdict::kOk) << k << " " << r[static_cast<std::size_t>(k)].note;
}

// The same sections without the tear: the edge strip that only the sections
// as captured show is sound wood, and no section is doubted.
TEST(SectionPipeline, KeepsTheSameSectionsWithoutTheTearOk) {
  const std::vector<SectionResult> r = push_with_edge_tear(false);
  ASSERT_EQ(r.size(), 4u);
  for (std::size_t k = 0; k < r.size(); ++k) EXPECT_EQ(r[k].verdict, Verdict::kOk) << k << " " << r[k].note;
}

TEST(SectionPipeline, RejectsASectionOfAnotherSizeNamingIt) {
  SectionPipeline pipe(PipelineConfig{});
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 1);
  const sim::RenderedSection shot = render(*spruce, sim::SectionConditions{}, 1);
  ASSERT_TRUE(pipe.push(as_mat(shot.rgb), "0000.png").is_ok());
  cv::Mat small(100, 100, CV_8UC3, cv::Scalar(200, 200, 200));
  const Result<SectionResult> r = pipe.push(small, "0001.png");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("0001.png"), std::string::npos);
  EXPECT_NE(r.status().message().find("100x100"), std::string::npos);
}

TEST(SectionPipeline, BinsTheVolumeAndKeepsTheRoi) {
  PipelineConfig config;
  config.roi = {100, 50, 640, 480};
  config.bin = 4;
  SectionPipeline pipe(config);
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 1);
  const sim::RenderedSection shot = render(*spruce, sim::SectionConditions{}, 1);
  Result<SectionResult> r = pipe.push(as_mat(shot.rgb), "0000.png");
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->mask.size(), cv::Size(640, 480));
  EXPECT_EQ(pipe.volume()->width(), 160);
  EXPECT_EQ(pipe.volume()->height(), 120);
  EXPECT_NEAR(pipe.volume()->spacing().x_um, 4 * 0.47, 1e-12);
}

// Same section under different lamp gain, white balance and stain uptake:
// the stain density barely moves, while the plain grey conversion does.
TEST(ColourNormaliser, StainDensitySurvivesLightAndStainDrift) {
  const auto spruce = sim::make_specimen(sim::Species::kSpruce, 2);
  sim::SectionConditions a, b;
  b.illumination_gain = 0.8;
  b.white_balance[0] = 1.08, b.white_balance[2] = 0.93;
  b.stain_intensity = 1.2;
  a.vignetting_corner_loss = b.vignetting_corner_loss = 0.2;
  const sim::RenderedSection ra = render(*spruce, a, 1), rb = render(*spruce, b, 2);
  auto mean_abs_diff = [&](ColourMode mode) {
    ColourNormaliser na(mode, 0.6), nb(mode, 0.6);
    const cv::Mat da = na.apply(as_mat(ra.rgb)).density, db = nb.apply(as_mat(rb.rgb)).density;
    return cv::mean(cv::abs(da - db))[0];
  };
  const double stain = mean_abs_diff(ColourMode::kStainDensity);
  const double grey = mean_abs_diff(ColourMode::kGrey);
  EXPECT_LT(stain, 0.05);
  EXPECT_GT(grey, 2 * stain);
}

TEST(LumenTracker, KeepsIdsOfLumensThatMoveLittle) {
  cv::Mat mask(200, 200, CV_8U, cv::Scalar(255));
  for (int i = 0; i < 4; ++i) cv::rectangle(mask, cv::Rect(10 + 45 * i, 20, 30, 30), cv::Scalar(0), cv::FILLED);
  LumenTracker tracker;
  const auto first = tracker.track(mask);
  EXPECT_EQ(first.born, 4);
  cv::Mat moved;
  cv::warpAffine(mask, moved, cv::Matx23d(1, 0, 2, 0, 1, 1), mask.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  cv::rectangle(moved, cv::Rect(20, 120, 40, 40), cv::Scalar(0), cv::FILLED);  // a new lumen
  const auto second = tracker.track(moved);
  EXPECT_EQ(second.kept, 4);
  EXPECT_EQ(second.born, 1);
  EXPECT_EQ(second.labels.at<int>(35, 27), first.labels.at<int>(35, 25));
  EXPECT_EQ(second.contours.size(), 5u);
}

// The run labelling against OpenCV's: on a first section the tracked ids are
// the components in raster order of their first pixel, as
// cv::connectedComponents numbers them (noise: many small lumens of odd
// shapes, some touching the edges); and the label image is optional, the
// contours carrying the same ids without it.
TEST(LumenTracker, LabelsLikeConnectedComponentsWithOrWithoutTheLabelImage) {
  cv::Mat noise(257, 311, CV_8U);
  cv::randu(noise, 0, 256);
  const cv::Mat mask = noise > 100;
  cv::Mat expected;
  const int n = cv::connectedComponents(mask == 0, expected, 4, CV_32S);
  LumenTracker with, without;
  const auto first = with.track(mask);
  EXPECT_EQ(first.born, n - 1);
  EXPECT_EQ(cv::countNonZero(first.labels != expected), 0);
  cv::Mat moved;  // the second section: shifted by a pixel, so some lumens keep their id and some do not
  cv::warpAffine(mask, moved, cv::Matx23d(1, 0, 1, 0, 1, 0), mask.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  const auto second = with.track(moved);
  EXPECT_GT(second.kept, 0);
  EXPECT_GT(second.born, 0);
  EXPECT_TRUE(without.track(mask, true, false).labels.empty());
  const auto bare = without.track(moved, true, false);
  EXPECT_EQ(bare.kept, second.kept);
  ASSERT_EQ(bare.contours.size(), second.contours.size());
  for (std::size_t i = 0; i < bare.contours.size(); ++i) {
    EXPECT_EQ(bare.contours[i].label, second.contours[i].label);
    EXPECT_EQ(bare.contours[i].label, second.labels.at<int>(bare.contours[i].points.front()));
  }
}

}  // namespace
}  // namespace wood3d::pipeline
