// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/section_pipeline.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "wood3d/pipeline/anomalies.h"
#include "wood3d/pipeline/colour.h"
#include "wood3d/pipeline/lumens.h"
#include "wood3d/pipeline/registration.h"
#include "wood3d/pipeline/threshold.h"
#include "wood3d/pipeline/elastic.h"

namespace wood3d::pipeline {

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kOk: return "ok";
    case Verdict::kLowConfidence: return "low_confidence";
    case Verdict::kFailed: return "failed";
  }
  return "unknown";
}

const char* motion_model_name(MotionModel m) {
  switch (m) {
    case MotionModel::kTranslation: return "translation";
    case MotionModel::kRigid: return "rigid";
    case MotionModel::kSimilarity: return "similarity";
    case MotionModel::kAffine: return "affine";
  }
  return "unknown";
}

Result<MotionModel> parse_motion_model(const std::string& name) {
  for (MotionModel m : {MotionModel::kTranslation, MotionModel::kRigid, MotionModel::kSimilarity, MotionModel::kAffine})
    if (name == motion_model_name(m)) return m;
  return invalid_argument("unknown motion model '" + name + "' (expected translation, rigid, similarity or affine)");
}

Result<ThresholdMethod> parse_threshold_method(const std::string& name) {
  if (name == "otsu") return ThresholdMethod::kOtsu;
  if (name == "binary") return ThresholdMethod::kBinary;
  if (name == "sauvola") return ThresholdMethod::kSauvola;
  return invalid_argument("unknown threshold method '" + name + "' (expected otsu, binary or sauvola)");
}

const char* deformation_name(Deformation d) { return d == Deformation::kNone ? "none" : "elastic"; }

Result<Deformation> parse_deformation(const std::string& name) {
  if (name == "none") return Deformation::kNone;
  if (name == "elastic") return Deformation::kElastic;
  return invalid_argument("unknown deformation '" + name + "' (expected none or elastic)");
}

Result<ColourMode> parse_colour_mode(const std::string& name) {
  if (name == "stain") return ColourMode::kStainDensity;
  if (name == "grey" || name == "gray") return ColourMode::kGrey;
  return invalid_argument("unknown colour mode '" + name + "' (expected stain or grey)");
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDensityToByte = 100.0;
// A section with this share of its pixels at the white point has its lumens
// clipped (colour.h); an unclipped one has almost none there.
constexpr double kSaturatedShare = 0.02;

// Pixel counts of a region by density (in 1/kDensityToByte), and how many of
// them another mask calls wall.
struct ShareHistogram {
  std::array<std::int64_t, 256> counts{};
  std::int64_t n = 0, walls = 0;

  // The cut c at which `density > c` covers as many pixels as `walls`.
  int matching_cut() const {
    std::int64_t above = n - counts[0];  // pixels with density > c, falling as c rises
    int best = 0;
    std::int64_t best_gap = std::llabs(above - walls);
    for (int c = 1; c < 255; ++c) {
      above -= counts[static_cast<std::size_t>(c)];
      const std::int64_t gap = std::llabs(above - walls);
      if (gap < best_gap) best = c, best_gap = gap;
    }
    return best;
  }
};

// The cut c (density in 1/kDensityToByte) at which `density8 > c` covers,
// inside `where`, the share of pixels that `wall` covers there. The wall
// share moves only slowly with the cut (edge pixels are a minority), so the
// match wants many pixels; but a tear or a fold must not move it. So: a cut
// per tile of a 4 x 4 grid, the tiles whose cut is among the quarter highest
// or lowest left out, and the match made on the rest together. Empty when
// too little overlaps.
std::optional<int> cut_for_wall_share(const cv::Mat& density8, const cv::Mat& where, const cv::Mat& wall) {
  constexpr int kTiles = 4;
  std::vector<ShareHistogram> tiles;
  for (int ty = 0; ty < kTiles; ++ty)
    for (int tx = 0; tx < kTiles; ++tx) {
      const int x0 = density8.cols * tx / kTiles, x1 = density8.cols * (tx + 1) / kTiles;
      const int y0 = density8.rows * ty / kTiles, y1 = density8.rows * (ty + 1) / kTiles;
      ShareHistogram h;
      for (int y = y0; y < y1; y += 2) {  // every other row: plenty of pixels, half the time
        const std::uint8_t* d = density8.ptr<std::uint8_t>(y);
        const std::uint8_t* m = where.ptr<std::uint8_t>(y);
        const std::uint8_t* v = wall.ptr<std::uint8_t>(y);
        for (int x = x0; x < x1; ++x)
          if (m[x] != 0) {
            ++h.counts[d[x]];
            ++h.n;
            h.walls += v[x] != 0;
          }
      }
      if (8 * h.n >= static_cast<std::int64_t>(x1 - x0) * (y1 - y0)) tiles.push_back(h);  // mostly inside the overlap
    }
  if (tiles.size() < 4) return std::nullopt;
  std::vector<std::pair<int, std::size_t>> by_cut;
  for (std::size_t i = 0; i < tiles.size(); ++i) by_cut.emplace_back(tiles[i].matching_cut(), i);
  std::sort(by_cut.begin(), by_cut.end());
  const std::size_t drop = by_cut.size() / 4;
  ShareHistogram kept;
  for (std::size_t j = drop; j + drop < by_cut.size(); ++j) {
    const ShareHistogram& h = tiles[by_cut[j].second];
    for (std::size_t c = 0; c < h.counts.size(); ++c) kept.counts[c] += h.counts[c];
    kept.n += h.n;
    kept.walls += h.walls;
  }
  return kept.matching_cut();
}

double ms_since(Clock::time_point& t) {
  const auto now = Clock::now();
  const double ms = std::chrono::duration<double, std::milli>(now - t).count();
  t = now;
  return ms;
}

cv::Matx23d to_cv(const Affine2& a) {
  return {a.m[0][0], a.m[0][1], a.m[0][2], a.m[1][0], a.m[1][1], a.m[1][2]};
}

// Global IoU of the lumen phase (mask == 0) of two masks of the same size,
// within `where` (all pixels when empty). Counted a band of rows at a time,
// so the intermediate masks stay in the cache instead of being four
// full-size images (bands wide enough that the calls cost nothing).
double lumen_iou(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where) {
  constexpr int kBand = 128;
  cv::Mat both, either;
  std::int64_t n_both = 0, n_either = 0;
  for (int y0 = 0; y0 < a.rows; y0 += kBand) {
    const cv::Range rows(y0, std::min(a.rows, y0 + kBand));
    cv::max(a.rowRange(rows), b.rowRange(rows), both);    // lumen in both: the larger is 0
    cv::min(a.rowRange(rows), b.rowRange(rows), either);  // lumen in either: the smaller is 0
    cv::compare(both, 0, both, cv::CMP_EQ);
    cv::compare(either, 0, either, cv::CMP_EQ);
    if (!where.empty()) {
      cv::bitwise_and(both, where.rowRange(rows), both);  // 255 & w is w: non-zero where w is
      cv::bitwise_and(either, where.rowRange(rows), either);
    }
    n_both += cv::countNonZero(both);
    n_either += cv::countNonZero(either);
  }
  return n_either == 0 ? 1.0 : static_cast<double>(n_both) / static_cast<double>(n_either);
}

// The tear test below works at quarter resolution: a block reads 0 only
// where all of its 4 x 4 pixels are lumen (an area mean of a 255 = wall
// mask), so walls thicken and lumens never join by the scaling.
constexpr int kTearScale = 4;
constexpr int kMinLumenPx = 4 * kTearScale * kTearScale;
cv::Mat quarter_wall(const cv::Mat& mask) {
  cv::Mat q;
  cv::resize(mask, q, cv::Size(mask.cols / kTearScale, mask.rows / kTearScale), 0, 0, cv::INTER_AREA);
  return q;
}

// `a` (full-resolution pixels) on quarter-resolution pixels: block centres
// sit at 4 x + 1.5 of the full image.
cv::Matx23d to_quarter(const Affine2& a) {
  constexpr double c = 0.5 * (kTearScale - 1);
  const auto t = [&](int i) { return (a.m[i][2] + c * (a.m[i][0] + a.m[i][1]) - c) / kTearScale; };
  return {a.m[0][0], a.m[0][1], t(0), a.m[1][0], a.m[1][1], t(1)};
}

// A tear takes the tissue out of a patch: there the lumens of the previous
// section run together into one void. Lumens never merge between sound
// sections (the walls between cells persist), so a lumen of this section
// that swallows two or more whole lumens of the previous one, with enough of
// the previous wall gone between them, is a tear. cur_wall and prev_wall
// are quarter_wall() images of one frame, `inside` a mask of it: only that
// is compared, the rest counted as wall, so that a tear cut by an edge
// stays one region.
struct Merge { int lumens = 0; int lost_wall_px = 0; };
Merge largest_lumen_merge(const cv::Mat& cur_wall, const cv::Mat& prev_wall, const cv::Mat& inside) {
  const cv::Size small = cur_wall.size();
  const cv::Mat cur_lumen = (cur_wall == 0) & inside, prev_lumen = (prev_wall == 0) & inside;
  cv::Mat cur_id, prev_id, prev_stats, centroids;
  const int n_cur = cv::connectedComponents(cur_lumen, cur_id, 4, CV_32S);
  const int n_prev = cv::connectedComponentsWithStats(prev_lumen, prev_id, prev_stats, centroids, 4, CV_32S);
  // Where each previous lumen went: a majority vote per lumen, then a count.
  std::vector<int> candidate(static_cast<std::size_t>(n_prev), 0), votes(static_cast<std::size_t>(n_prev), 0);
  std::vector<int> lost(static_cast<std::size_t>(n_cur), 0);
  for (int y = 0; y < small.height; ++y) {
    const int* c = cur_id.ptr<int>(y);
    const int* p = prev_id.ptr<int>(y);
    const std::uint8_t* w = prev_wall.ptr<std::uint8_t>(y);
    for (int x = 0; x < small.width; ++x) {
      if (c[x] == 0) continue;
      // Lost wall: blocks that were mostly wall (the previous section is
      // resampled, so its lumen edges read in between).
      if (w[x] > 127) ++lost[static_cast<std::size_t>(c[x])];
      if (p[x] == 0) continue;
      const auto j = static_cast<std::size_t>(p[x]);
      if (votes[j] == 0) candidate[j] = c[x];
      votes[j] += candidate[j] == c[x] ? 1 : -1;
    }
  }
  std::vector<int> inside_candidate(static_cast<std::size_t>(n_prev), 0);
  for (int y = 0; y < small.height; ++y) {
    const int* c = cur_id.ptr<int>(y);
    const int* p = prev_id.ptr<int>(y);
    for (int x = 0; x < small.width; ++x)
      if (p[x] != 0 && c[x] == candidate[static_cast<std::size_t>(p[x])]) ++inside_candidate[static_cast<std::size_t>(p[x])];
  }
  constexpr int kBlock = kTearScale * kTearScale;
  std::vector<int> swallowed(static_cast<std::size_t>(n_cur), 0);
  for (int j = 1; j < n_prev; ++j) {
    const int area = prev_stats.at<int>(j, cv::CC_STAT_AREA);
    // Whole lumens of a real cell: 2 x 2 blocks at least. A walnut fibre's
    // lumen is only some 100-250 px, and a tear through the fibre matrix
    // runs those together; a smaller speck could be a lumen cut in two by
    // a noisy block, which the lost-wall floor below rules out anyway.
    if (area * kBlock >= kMinLumenPx && candidate[static_cast<std::size_t>(j)] != 0 && 10 * inside_candidate[static_cast<std::size_t>(j)] >= 9 * area)
      ++swallowed[static_cast<std::size_t>(candidate[static_cast<std::size_t>(j)])];
  }
  Merge worst;
  for (int c = 1; c < n_cur; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const int lost_px = kBlock * lost[k];
    if (swallowed[k] >= 2 && lost_px > worst.lost_wall_px) worst = {swallowed[k], lost_px};
  }
  return worst;
}

// The tear test on the sections as captured, not in the reference frame:
// the previous section's quarter wall image is mapped into this section's
// image, and all that both images show is compared. A tear at the image
// edge often lies mostly outside the reference frame (the first section's
// field of view), where the registered masks do not reach.
Merge lumen_merge_as_captured(const cv::Mat& cur_wall, const cv::Mat& prev_wall, const Affine2& cur_to_ref,
                              const Affine2& prev_to_ref) {
  const cv::Matx23d prev_to_cur = to_quarter(cur_to_ref.inverse() * prev_to_ref);
  cv::Mat prev_here, inside;
  cv::warpAffine(prev_wall, prev_here, prev_to_cur, cur_wall.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(255));
  // Where the previous image reaches, with a block's margin for the resampling.
  cv::warpAffine(cv::Mat(prev_wall.size(), CV_8U, cv::Scalar(255)), inside, prev_to_cur, cur_wall.size(), cv::INTER_LINEAR,
                 cv::BORDER_CONSTANT, cv::Scalar(0));
  inside = inside == 255;
  return largest_lumen_merge(cur_wall, prev_here, inside);
}

// A plausible section-to-section motion: anything else is a failed fit.
bool plausible(const Affine2& a, cv::Size size) {
  const double sx = std::hypot(a.m[0][0], a.m[1][0]), sy = std::hypot(a.m[0][1], a.m[1][1]);
  const double angle = std::atan2(a.m[1][0], a.m[0][0]) * 180.0 / 3.141592653589793;
  return sx > 0.9 && sx < 1.1 && sy > 0.9 && sy < 1.1 && std::fabs(angle) < 10 &&
         std::fabs(a.m[0][2]) < 0.5 * size.width + 200 && std::fabs(a.m[1][2]) < 0.5 * size.height + 200;
}

}  // namespace

namespace {

// The whole map of a section into the reference frame, as resampling uses
// it. Its tables are kept from one section to the next: on a virtual
// machine a fresh 10 MB of page faults costs more than filling them.
struct Resampler {
  Affine2 affine;
  bool has_field = false;
  cv::Mat source, map1, map2;  // the field's backward map and its fixed-point remap tables
  cv::Mat coverage;            // CV_8U, full reference size: where the section's image lies

  void set(const SectionResult& r, cv::Size size) {
    affine = r.to_reference;
    has_field = !r.field.empty();
    coverage.create(size, CV_8U);
    if (!has_field) {
      coverage.setTo(0);
      const double w = size.width - 1.0, h = size.height - 1.0;
      std::vector<cv::Point> corners;
      for (const Point2 c : {Point2{0, 0}, Point2{w, 0}, Point2{w, h}, Point2{0, h}}) {
        const Point2 p = affine.apply(c);
        corners.emplace_back(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
      }
      cv::fillConvexPoly(coverage, corners, cv::Scalar(255));
      return;
    }
    r.field.source_map(affine, &source);
    const float xmax = static_cast<float>(size.width - 1), ymax = static_cast<float>(size.height - 1);
    for (int y = 0; y < size.height; ++y) {
      const float* m = source.ptr<float>(y);
      std::uint8_t* c = coverage.ptr<std::uint8_t>(y);
      for (int x = 0; x < size.width; ++x)
        c[x] = m[2 * x] >= 0 && m[2 * x] <= xmax && m[2 * x + 1] >= 0 && m[2 * x + 1] <= ymax ? 255 : 0;
    }
    cv::convertMaps(source, cv::noArray(), map1, map2, CV_16SC2);
  }

  void warp(const cv::Mat& image, cv::Mat& out, const cv::Scalar& outside = cv::Scalar::all(0)) const {
    if (!has_field)
      cv::warpAffine(image, out, to_cv(affine), image.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, outside);
    else
      cv::remap(image, out, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, outside);
  }
};

std::string fixed(double v, int digits) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

}  // namespace

struct SectionPipeline::State {
  explicit State(const PipelineConfig& c)
      : colour(c.colour, c.input_gamma),
        thresholder(c.threshold),
        window(std::max(1, c.elastic.window_sections)),
        shape(std::max(1, c.elastic.window_sections), std::max(1, c.elastic.shape_sections)) {}
  ColourNormaliser colour;
  AnomalyDetector anomalies;
  Thresholder thresholder;
  LumenTracker lumens;
  cv::Size size;
  cv::Rect roi;
  int pushed = 0;
  // Registration: the last good section and the keyframe, with their maps
  // into the reference frame.
  std::shared_ptr<RegistrationTemplate> previous, keyframe;
  std::shared_ptr<RegistrationTemplate> candidate;  // this section's, until it is judged
  Affine2 previous_to_ref, keyframe_to_ref;
  int keyframe_index = 0;
  WindowReference window;      // the last good sections as registered: the elastic stage's reference
  cv::Mat window_mean, window_valid;  // its mean, kept between sections (as the buffers below)
  std::unique_ptr<ElasticTemplate> elastic;  // its buffers are reused
  StackShape shape;                          // the stack's shape: fields are given relative to its mean
  Resampler resample;
  cv::Mat density8, warped8, registered_reg;
  cv::Mat previous_raw_mask;   // as captured, for the unregistered continuity
  cv::Mat previous_good_wall;  // the last good section as captured, quarter_wall() (the tear test)
  cv::Mat previous_ref_mask;   // last good section in the reference frame (ROI)
  cv::Mat previous_coverage;   // where that section's image lies in the reference frame (ROI)
  std::optional<Volume> volume;
};

SectionPipeline::SectionPipeline(PipelineConfig config)
    : config_(config), state_(std::make_unique<State>(config_)) {}
SectionPipeline::~SectionPipeline() = default;

const Volume* SectionPipeline::volume() const { return state_->volume ? &*state_->volume : nullptr; }

Status SectionPipeline::append_gap() {
  if (!state_->volume) return failed_precondition("a gap before the first section: the volume starts at the first image");
  return state_->volume->repeat_last();
}

// The affine stage: a match with the previous good section, checked against
// the keyframe; the verdict of a failed or doubtful match.
void SectionPipeline::register_affine(const RegistrationTemplate& self, SectionResult& out) {
  State& s = *state_;
  const Registration to_prev = s.previous->align(self);
  const Affine2 chained = s.previous_to_ref * to_prev.moving_to_fixed;
  // Match the keyframe too, starting from the chained estimate: the
  // keyframe path has no error accumulated since the keyframe.
  const Registration to_key = s.keyframe->refine(self, s.keyframe_to_ref.inverse() * chained);
  // The keyframe's match is taken whenever it is trustworthy and agrees
  // with the chain to within a couple of pixels; its correlation is
  // naturally lower (the wood changes along the fibre), so it is not
  // compared with the previous section's.
  const Affine2 via_key = s.keyframe_to_ref * to_key.moving_to_fixed;
  if (to_key.confidence >= config_.failed_confidence && mean_corner_distance(via_key, chained, s.size.width, s.size.height) < 2.0) {
    out.to_reference = via_key;
    out.confidence = std::max(to_key.confidence, to_prev.confidence);
  } else {
    out.to_reference = chained;
    out.confidence = to_prev.confidence;
    out.note = "matched the previous section only";
  }
  out.affine_confidence = out.confidence;
  // With the elastic stage to come, a weak affine match is not yet a failed
  // one: a distorted section matches well only with its field (judge()).
  const bool weak = config_.elastic.mode == Deformation::kNone && out.confidence < config_.failed_confidence;
  if (!plausible(out.to_reference.inverse() * s.previous_to_ref, s.size) || weak) {
    out.verdict = Verdict::kFailed;
    out.note = "no reliable match with section " + std::string(to_prev.converged ? "(converged)" : "(did not converge)") +
               "; kept with the transform of the last good section";
    out.to_reference = s.previous_to_ref;
  }
}

// The elastic stage, against the window of last good sections. The
// confidence of the whole map replaces the affine one: a sound section that
// the knife compressed or the mounting waved matches well only now.
void SectionPipeline::register_elastic(const cv::Mat& reg, SectionResult& out) {
  State& s = *state_;
  const ElasticConfig& e = config_.elastic;
  if (e.mode == Deformation::kNone || out.verdict == Verdict::kFailed || s.window.empty()) return;
  s.window.mean(&s.window_mean, &s.window_valid);
  if (!s.elastic) s.elastic = std::make_unique<ElasticTemplate>(ElasticParams{e.grid_spacing_px, e.regularisation});
  ElasticTemplate& tmpl = *s.elastic;
  tmpl.reset(s.window_mean, s.window_valid);
  ElasticFit fit = fit_field(reg, out.to_reference);
  if (!fit.plausible) {
    // The affine match with the previous section can lock a cell off where
    // a distortion bends the section; matched afresh against the window
    // (the mean the field is fitted to), it usually does not.
    cv::Mat mean8;
    s.window_mean.convertTo(mean8, CV_8U, 255.0);
    const RegistrationTemplate window(mean8, config_.motion);
    RegistrationLimits limits;
    limits.scales = {0.94, 0.97, 1.0, 1.03, 1.06};  // the knife compresses sections by 0-8 %
    const Registration again = window.align(reg, limits);
    if (plausible(again.moving_to_fixed.inverse() * s.previous_to_ref, s.size)) {
      ElasticFit second = fit_field(reg, again.moving_to_fixed);
      if (second.plausible) fit = std::move(second);
    }
  }
  // The field the section is given: its distortion less the stack's mean
  // one (StackShape); it must not fold either.
  DisplacementField relative, given;
  FieldStats given_stats;
  if (fit.plausible) {
    relative = s.shape.relative(fit.field);
    given = s.shape.centred(relative);
    given_stats = given.stats();
    if (given_stats.min_jacobian <= 0) fit.stats = given_stats, fit.plausible = false;
  }
  if (!fit.plausible) {
    out.verdict = Verdict::kLowConfidence;
    out.note = fit.stats.min_jacobian <= 0
                   ? "the section's field folds (least Jacobian " + fixed(fit.stats.min_jacobian, 2) + "): left affine"
                   : "a distortion of " + fixed(fit.stats.max_px, 1) + " px beyond the affine (plausible: up to " +
                         fixed(e.max_displacement_px, 1) + "): left affine";
    return;
  }
  out.to_reference = fit.affine;
  out.relative_field = std::move(relative);
  out.field = std::move(given);
  out.field_stats = given_stats;
  out.confidence = fit.confidence;
}

// One elastic fit from an affine estimate. The matrix becomes the best
// affine of the whole map, and the limit applies to what no affine holds
// (not to what the affine stage missed).
SectionPipeline::ElasticFit SectionPipeline::fit_field(const cv::Mat& reg, const Affine2& to_reference) {
  ElasticResult r = state_->elastic->estimate(reg, to_reference);
  ElasticFit fit;
  fit.affine = to_reference;
  r.field.absorb_affine(&fit.affine);
  fit.stats = r.field.stats();
  fit.plausible = fit.stats.min_jacobian > 0 && fit.stats.max_px <= config_.elastic.max_displacement_px;
  fit.field = std::move(r.field);
  fit.confidence = r.confidence;
  return fit;
}

// Verdicts that need the registered section: a weak match, the same slide
// imaged again, a bubble, dust or a fold.
void SectionPipeline::judge(SectionResult& out) {
  State& s = *state_;
  if (out.verdict != Verdict::kOk) return;
  if (out.confidence < config_.failed_confidence) {
    out.verdict = Verdict::kFailed;
    out.note = "no reliable match after the elastic stage (confidence " + fixed(out.confidence, 2) +
               "); kept with the transform of the last good section";
    out.to_reference = s.previous_to_ref;
    out.field = DisplacementField();
    out.relative_field = DisplacementField();  // nor does the global pass give it one
    out.field_stats = {};
    return;
  }
  if (out.confidence < config_.low_confidence) {
    out.verdict = Verdict::kLowConfidence;
    out.note = "weak match";
    return;
  }
  if (config_.unmoved_px > 0) {
    const double moved = mean_corner_distance(out.to_reference, s.previous_to_ref, s.size.width, s.size.height);
    if (moved < config_.unmoved_px) {
      out.verdict = Verdict::kLowConfidence;
      out.note = "moved " + fixed(moved, 2) + " px against the previous section: the same slide imaged again?";
      return;
    }
  }
  // Dust, a bubble or a fold on the section: registered and kept, but it
  // must not become the template the next section is matched against.
  std::vector<Anomaly> serious;
  for (const Anomaly& a : out.anomalies)
    if (a.serious) serious.push_back(a);
  if (!serious.empty()) {
    out.verdict = Verdict::kLowConfidence;
    out.note = "not stained wood: " + AnomalyDetector::describe(serious) + " (a bubble, dust or a fold?)";
  }
}

Status SectionPipeline::start_stack(const cv::Mat& rgb, const std::string& name) {
  State& s = *state_;
  s.size = rgb.size();
  const Roi& r = config_.roi;
  s.roi = r.whole() ? cv::Rect(0, 0, rgb.cols, rgb.rows) : cv::Rect(r.x, r.y, r.width, r.height);
  if ((s.roi & cv::Rect(0, 0, rgb.cols, rgb.rows)) != s.roi)
    return invalid_argument(name + ": ROI " + std::to_string(r.x) + "," + std::to_string(r.y) + "," +
                            std::to_string(r.width) + "," + std::to_string(r.height) + " lies outside the " +
                            std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows) + " reference image");
  if (config_.bin < 1 || config_.bin > 64) return invalid_argument("bin = " + std::to_string(config_.bin) + ": must be in 1..64");
  Spacing sp = config_.spacing;
  sp.x_um *= config_.bin;
  sp.y_um *= config_.bin;
  s.volume.emplace(s.roi.width / config_.bin, s.roi.height / config_.bin, sp);
  return Status::ok();
}

// Lumens at the white point: the light a clear pixel would have given is
// cut off, so the flat field reads too dark, and a wall edge pixel mostly
// clear reads as clear as a lumen. The half-covered level cannot be placed
// from this section's own pixels. 15 µm away, the previous good section
// shows nearly the same walls, so the cut is the one that gives this section
// that section's wall share where the two overlap (measured in
// docs/pipeline.md: the matched sections' porosity errors are those of the
// unclipped ones). Not for a failed section, whose place in the reference
// frame is not known; a doubtful one (the same slide again, a bubble) still
// matches: the tiles a defect moves are left out. Otsu only: the binary
// filter's and Sauvola's limits are the user's or their own statistics'.
// Returns the cut in 1/kDensityToByte.
double SectionPipeline::matched_cut(const cv::Mat& warped8, const cv::Mat& coverage, bool saturated, SectionResult& out) {
  State& s = *state_;
  double cut_in_bytes = out.threshold * kDensityToByte;
  if (!saturated || out.verdict == Verdict::kFailed || s.pushed == 0 || config_.threshold.method != ThresholdMethod::kOtsu)
    return cut_in_bytes;
  cv::Mat common;
  cv::bitwise_and(coverage, s.previous_coverage, common);
  // Clipping only ever makes edge pixels read clearer, so the matched cut
  // may lower the section's own threshold, never raise it.
  if (const std::optional<int> cut = cut_for_wall_share(warped8(s.roi), common, s.previous_ref_mask)) {
    out.threshold_matched = true;
    if (*cut < cut_in_bytes) {
      cut_in_bytes = *cut;  // exactly the matched count: cut / 100 * 100 need not be
      out.threshold = *cut / kDensityToByte;
    }
  }
  return cut_in_bytes;
}

// Continuity with the previous section, registered and as captured; and a
// local disagreement large enough to be a tear, a fold or a bubble.
void SectionPipeline::compare_with_previous(const cv::Mat& coverage, const cv::Mat& raw_mask, const cv::Mat& own_wall,
                                            SectionResult& out) {
  State& s = *state_;
  cv::Mat common;
  cv::bitwise_and(coverage, s.previous_coverage, common);
  out.continuity_registered = lumen_iou(out.mask, s.previous_ref_mask, common);
  out.continuity_unregistered = lumen_iou(raw_mask, s.previous_raw_mask, cv::Mat());
  if (out.verdict != Verdict::kOk) return;
  // At 1/4 resolution: a 9 px opening there removes the thin slivers that
  // every wall edge contributes, and costs 1/16 of full size.
  cv::Mat differ, small;
  cv::bitwise_xor(out.mask, s.previous_ref_mask, differ);
  cv::bitwise_and(differ, common, differ);
  cv::resize(differ, small, cv::Size(differ.cols / 4, differ.rows / 4), 0, 0, cv::INTER_AREA);
  small = small > 127;
  cv::morphologyEx(small, small, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  cv::Mat cc, stats, centroids;
  const int n = cv::connectedComponentsWithStats(small, cc, stats, centroids, 8, CV_32S);
  int largest = 0;
  for (int c = 1; c < n; ++c) largest = std::max(largest, 16 * stats.at<int>(c, cv::CC_STAT_AREA));
  // A tapering tracheid closing its lumen changes ~4000 px; tears, folds
  // and bubbles are larger.
  if (largest > 9000) {
    out.verdict = Verdict::kLowConfidence;
    out.note = "a region of " + std::to_string(largest) + " px disagrees with the previous section (tear, fold or bubble?)";
  } else if (const Merge merge = lumen_merge_as_captured(own_wall, s.previous_good_wall, out.to_reference, s.previous_to_ref);
             merge.lumens >= 2 && merge.lost_wall_px >= 1000) {
    out.verdict = Verdict::kLowConfidence;
    out.note = std::to_string(merge.lumens) + " lumens of the previous section run into one, " +
               std::to_string(merge.lost_wall_px) + " px of wall gone between them (a tear?)";
  }
}

Result<SectionResult> SectionPipeline::push(const cv::Mat& rgb, const std::string& name) {
  State& s = *state_;
  if (rgb.empty() || rgb.type() != CV_8UC3) return invalid_argument(name + ": expected an 8-bit RGB image");
  if (s.pushed == 0) {
    WOOD3D_RETURN_IF_ERROR(start_stack(rgb, name));
  } else if (rgb.size() != s.size) {
    return invalid_argument(name + ": image is " + std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows) +
                            ", the first section was " + std::to_string(s.size.width) + "x" + std::to_string(s.size.height));
  }
  SectionResult out;
  out.index = s.pushed;
  out.name = name;
  try {
    WOOD3D_RETURN_IF_ERROR(process(rgb, out));
  } catch (const cv::Exception& e) {
    return internal_error(name + ": OpenCV: " + e.what());
  }
  ++s.pushed;
  return out;
}

Result<SectionResult> SectionPipeline::replay(const cv::Mat& rgb, const std::string& name, const SectionResult& first_pass) {
  struct Given {  // set for this push only, whatever push does
    const SectionResult*& slot;
    ~Given() { slot = nullptr; }
  } given{given_};
  given_ = &first_pass;
  return push(rgb, name);
}

// Registration (affine, elastic) and the verdicts that need the map; on a
// replay, the given map and verdict.
// Times the affine part into out.timings.register_ms.
void SectionPipeline::register_section(const cv::Mat& reg, const cv::Mat& reg8, SectionResult& out) {
  State& s = *state_;
  auto t = Clock::now();
  if (given_ != nullptr) {
    out.to_reference = given_->to_reference;
    out.field = given_->field;
    out.field_stats = given_->field_stats;
    out.relative_field = given_->relative_field;
    out.affine_confidence = given_->affine_confidence;
    out.confidence = given_->confidence;
    out.verdict = given_->verdict;
    out.note = given_->note;
    out.timings.register_ms = ms_since(t);
    return;
  }
  // Built before matching: most sections become the next template, and
  // the match reuses its image levels.
  auto self = std::make_shared<RegistrationTemplate>(reg, config_.motion);
  if (s.pushed == 0) {
    out.to_reference = Affine2::identity();
    out.confidence = out.affine_confidence = 1.0;
  } else {
    register_affine(*self, out);
  }
  s.candidate = std::move(self);
  out.timings.register_ms = ms_since(t);
  register_elastic(reg8, out);
  if (s.pushed > 0) judge(out);
}

// The stages in order (section_pipeline.h), each timed.
Status SectionPipeline::process(const cv::Mat& rgb, SectionResult& out) {
  State& s = *state_;
  auto t = Clock::now();
  const DensityImage density = s.colour.apply(rgb);
  out.timings.normalise_ms = ms_since(t);
  if (!density.log_background.empty())
    out.anomalies = s.anomalies.find(rgb, density.log_background, s.colour.stain_vector(), config_.input_gamma);
  out.timings.inspect_ms = ms_since(t);

  // A saturated section's own threshold is off (matched_cut): it does not
  // join the history the next sections' thresholds are smoothed with.
  out.saturated_share = density.saturated_share;
  const bool saturated = density.saturated_share >= kSaturatedShare;
  const Thresholder::Outcome pre = s.thresholder.apply(density.density, density.wall_od, !saturated);
  out.raw_threshold = pre.raw;
  out.threshold = pre.smoothed;
  out.timings.threshold_ms = ms_since(t);

  // The registration image (not on a replay: its map is given). The elastic
  // stage and its window work in 8 bits (a density of 1.5, the registration
  // image's cap, as 255).
  cv::Mat reg, reg8;
  if (given_ == nullptr) {
    reg = registration_image(config_.prefilter ? pre.mask : density.density, config_.prefilter);
    reg8 = reg;
    if (reg.depth() != CV_8U) reg.convertTo(reg8, CV_8U, 255.0 / 1.5);
  }
  const double prepared_ms = ms_since(t);
  register_section(reg, reg8, out);
  Resampler& resample = s.resample;
  resample.set(out, s.size);
  out.timings.elastic_ms = ms_since(t) - out.timings.register_ms;
  out.timings.register_ms += prepared_ms;

  // Segment in the reference frame, with the section's own threshold.
  // Resampled as 8-bit (density x 100, so 0..2.55): OpenCV's fixed-point
  // bilinear warp is several times faster than the float one, and a step
  // of 0.01 of a wall's density is far below the noise.
  cv::Mat& density8 = s.density8;
  cv::Mat& warped8 = s.warped8;
  density.density.convertTo(density8, CV_8U, kDensityToByte);
  resample.warp(density8, warped8);
  const cv::Mat coverage = resample.coverage(s.roi);
  const double cut_in_bytes = matched_cut(warped8, coverage, saturated, out);
  cv::Mat mask_full;
  if (config_.threshold.method == ThresholdMethod::kOtsu) {
    // A plain cut compares as well in hundredths: no float image needed.
    cv::compare(warped8, cut_in_bytes, mask_full, cv::CMP_GT);
  } else {
    cv::Mat density_ref;
    warped8.convertTo(density_ref, CV_32F, 1.0 / kDensityToByte);
    mask_full = s.thresholder.apply_fixed(density_ref, out.threshold);
  }
  // A compact copy only when the ROI is part of the image.
  out.mask = s.roi.size() == s.size ? mask_full : mask_full(s.roi).clone();
  // Porosity of what the section shows: the void outside its image is not lumen.
  {
    cv::Mat shown_wall;
    cv::bitwise_and(out.mask, coverage, shown_wall);
    const int shown = cv::countNonZero(coverage);
    out.porosity = shown > 0 ? 1.0 - static_cast<double>(cv::countNonZero(shown_wall)) / shown : 0.0;
  }
  out.timings.segment_ms = ms_since(t);

  LumenTracker::Outcome lumens = s.lumens.track(out.mask, true, config_.keep_lumen_labels);
  out.lumen_labels = std::move(lumens.labels);
  out.contours = std::move(lumens.contours);
  out.timings.label_ms = ms_since(t);

  // This section as captured, for the tear test now and, if it is good,
  // for the next section's: cut where its registered mask was cut.
  const cv::Mat own_wall = quarter_wall(out.threshold == pre.smoothed ? pre.mask
                                                                      : s.thresholder.apply_fixed(density.density, out.threshold));
  if (s.pushed > 0 && given_ == nullptr) compare_with_previous(coverage, pre.mask, own_wall, out);

  cv::Mat slice = out.mask;
  if (config_.bin > 1) {
    cv::Mat f;
    out.mask.convertTo(f, CV_32F, 1.0 / 255.0);
    cv::resize(f, f, cv::Size(s.volume->width(), s.volume->height()), 0, 0, cv::INTER_AREA);
    slice = f > 0.5;
  }
  WOOD3D_RETURN_IF_ERROR(s.volume->append(slice));
  out.timings.append_ms = ms_since(t);

  // Only good sections become templates; a failed or doubtful one is kept
  // but the chain continues from the last good section.
  // (A replay keeps no templates: its maps are given.)
  if (s.pushed == 0 || out.verdict == Verdict::kOk) {
    s.previous = s.candidate;
    s.previous_to_ref = out.to_reference;
    s.previous_ref_mask = out.mask;
    coverage.copyTo(s.previous_coverage);  // resample.coverage is written again by the next section
    s.previous_good_wall = own_wall;
    if (s.pushed == 0 || out.index - s.keyframe_index >= config_.keyframe_interval) {
      s.keyframe = s.candidate;
      s.keyframe_to_ref = out.to_reference;
      s.keyframe_index = out.index;
    }
    if (config_.elastic.mode != Deformation::kNone && given_ == nullptr) {
      resample.warp(reg8, s.registered_reg);
      s.window.add(s.registered_reg, resample.coverage);
      s.shape.add(out.relative_field, out.field);
    }
  }
  s.previous_raw_mask = pre.mask;
  out.timings.register_ms += ms_since(t);  // keeping the template is registration work

  if (config_.keep_registered_rgb) resample.warp(rgb, out.registered_rgb);
  return Status::ok();
}

}  // namespace wood3d::pipeline
