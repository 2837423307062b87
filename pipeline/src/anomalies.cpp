// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/anomalies.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "wood3d/pipeline/threshold.h"

namespace wood3d::pipeline {
namespace {

constexpr int kShrink = 2;

// Connected regions of a half-resolution mask, at least `min_area`
// full-resolution pixels large, as full-resolution findings.
// Labelled only within the bounding box of what is set: most sections have
// nothing, and labelling with statistics is the detector's dearest step.
std::vector<Anomaly> regions(const cv::Mat& mask, AnomalyKind kind, int min_area) {
  std::vector<Anomaly> out;
  if (cv::countNonZero(mask) * kShrink * kShrink < min_area) return out;
  const cv::Rect roi = cv::boundingRect(mask);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask(roi), labels, stats, centroids, 8, CV_32S);
  for (int c = 1; c < n; ++c) {
    const int area = stats.at<int>(c, cv::CC_STAT_AREA) * kShrink * kShrink;
    if (area < min_area) continue;
    Anomaly a;
    a.kind = kind;
    a.area_px = area;
    a.parts = 1;
    a.box = cv::Rect((roi.x + stats.at<int>(c, cv::CC_STAT_LEFT)) * kShrink, (roi.y + stats.at<int>(c, cv::CC_STAT_TOP)) * kShrink,
                     stats.at<int>(c, cv::CC_STAT_WIDTH) * kShrink, stats.at<int>(c, cv::CC_STAT_HEIGHT) * kShrink);
    out.push_back(a);
  }
  return out;
}

}  // namespace

const char* anomaly_name(AnomalyKind kind) {
  switch (kind) {
    case AnomalyKind::kOpaque: return "opaque";
    case AnomalyKind::kDoubleLayer: return "double_layer";
  }
  return "?";
}

namespace {

// The neutral direction: (1,1,1) with its stain component removed; empty
// for a grey stain, which leaves nothing to tell dust from wood by.
std::optional<std::array<float, 3>> neutral_direction(const std::array<float, 3>& stain) {
  std::array<float, 3> neutral{1.0f, 1.0f, 1.0f};
  const float along = stain[0] + stain[1] + stain[2];
  float n2 = 0;
  for (std::size_t c = 0; c < 3; ++c) {
    neutral[c] -= along * stain[c];
    n2 += neutral[c] * neutral[c];
  }
  if (n2 < 1e-6f) return std::nullopt;
  for (float& v : neutral) v /= std::sqrt(n2);
  return neutral;
}

// The optical density of every half-resolution pixel along the stain and
// the neutral directions. Encoded values are linear light to the power
// gamma: dividing the log by gamma gives the optical density of the specimen.
void split_densities(const cv::Mat& half, const cv::Mat& background, const std::array<float, 3>& stain,
                     const std::array<float, 3>& neutral, double input_gamma, cv::Mat& stain_od, cv::Mat& neutral_od) {
  const float inv_gamma = static_cast<float>(1.0 / std::max(0.05, input_gamma));
  std::array<float, 256> nlog{};
  for (int v = 0; v < 256; ++v) nlog[static_cast<std::size_t>(v)] = -std::log(std::max(0.5f, static_cast<float>(v)));
  stain_od.create(half.size(), CV_32F);
  neutral_od.create(half.size(), CV_32F);
  for (int y = 0; y < half.rows; ++y) {
    const auto* p = half.ptr<cv::Vec3b>(y);
    const auto* b = background.ptr<cv::Vec3f>(y);
    auto* s = stain_od.ptr<float>(y);
    auto* n = neutral_od.ptr<float>(y);
    for (int x = 0; x < half.cols; ++x) {
      float od[3];
      for (int c = 0; c < 3; ++c) od[c] = (b[x][c] + nlog[p[x][c]]) * inv_gamma;
      s[x] = od[0] * stain[0] + od[1] * stain[1] + od[2] * stain[2];
      n[x] = od[0] * neutral[0] + od[1] * neutral[1] + od[2] * neutral[2];
    }
  }
}

// The typical single wall: median stain density of what Otsu calls wall
// (samples and walls: reused buffers). Empty without any.
std::optional<double> typical_wall(const cv::Mat& stain_od, std::vector<float>& samples, std::vector<float>& walls) {
  samples.clear();
  samples.reserve(stain_od.total() / 4 + 1);
  for (int y = 0; y < stain_od.rows; y += 2) {
    const auto* s = stain_od.ptr<float>(y);
    for (int x = 0; x < stain_od.cols; x += 2) samples.push_back(s[x]);
  }
  const float top = *std::max_element(samples.begin(), samples.end());
  if (!(top > 0)) return std::nullopt;
  const double split = otsu_threshold(samples, 0.0, top, 256);
  walls.clear();
  for (float v : samples)
    if (v > split) walls.push_back(v);
  if (walls.empty()) return std::nullopt;
  std::nth_element(walls.begin(), walls.begin() + static_cast<std::ptrdiff_t>(walls.size() / 2), walls.end());
  return walls[walls.size() / 2];
}

}  // namespace

std::vector<Anomaly> AnomalyDetector::find(const cv::Mat& rgb, const cv::Mat& log_background,
                                           const std::array<float, 3>& stain, double input_gamma) const {
  Scratch& k = scratch_;
  cv::resize(rgb, k.half, cv::Size(rgb.cols / kShrink, rgb.rows / kShrink), 0, 0, cv::INTER_AREA);
  cv::resize(log_background, k.background, k.half.size(), 0, 0, cv::INTER_LINEAR);
  const std::optional<std::array<float, 3>> neutral = neutral_direction(stain);
  if (!neutral) return {};
  split_densities(k.half, k.background, stain, *neutral, input_gamma, k.stain_od, k.neutral_od);
  const std::optional<double> wall = typical_wall(k.stain_od, k.samples, k.walls);
  if (!wall) return {};

  cv::compare(k.neutral_od, config_.opaque_od, k.opaque, cv::CMP_GT);
  cv::compare(k.stain_od, config_.double_layer_ratio * *wall, k.dense, cv::CMP_GT);
  // Dust is dense along the stain vector too: a double layer is dense
  // wood, away from anything opaque.
  cv::dilate(k.opaque, k.near_opaque, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  cv::subtract(k.dense, k.near_opaque, k.dense);  // saturating: dense and not near opaque

  // Opaque things are kept as they are: a bubble's rim is only a few
  // pixels wide. Double layers are opened first (the noise of the darkest
  // walls leaves single pixels), and a fold shows as many pieces, one
  // wherever a wall of the flap lies over a wall of the section, along a
  // band: they are one finding.
  std::vector<Anomaly> out = regions(k.opaque, AnomalyKind::kOpaque, config_.min_opaque_px);
  cv::morphologyEx(k.dense, k.dense, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  const std::vector<Anomaly> pieces = regions(k.dense, AnomalyKind::kDoubleLayer, config_.min_double_layer_px);
  if (!pieces.empty()) {
    Anomaly fold = pieces.front();
    for (std::size_t i = 1; i < pieces.size(); ++i) {
      fold.area_px += pieces[i].area_px;
      fold.box |= pieces[i].box;
      ++fold.parts;
    }
    out.push_back(fold);
  }
  for (Anomaly& a : out) a.serious = serious(a);
  std::sort(out.begin(), out.end(), [](const Anomaly& a, const Anomaly& b) { return a.area_px > b.area_px; });
  return out;
}

bool AnomalyDetector::serious(const Anomaly& a) const {
  if (a.kind == AnomalyKind::kDoubleLayer)
    return a.area_px >= config_.large_double_layer_px || a.parts >= config_.double_layer_pieces;
  return a.area_px >= config_.large_opaque_px || std::max(a.box.width, a.box.height) >= config_.large_opaque_extent_px;
}

std::string AnomalyDetector::describe(const std::vector<Anomaly>& found) {
  std::string s;
  for (std::size_t i = 0; i < found.size(); ++i) {
    const Anomaly& a = found[i];
    if (i > 0) s += i + 1 == found.size() ? " and " : ", ";
    s += std::string(anomaly_name(a.kind)) + " " + std::to_string(a.area_px) + " px";
    if (a.parts > 1) s += " in " + std::to_string(a.parts) + " pieces";
    s += " in " + std::to_string(a.box.width) + "x" + std::to_string(a.box.height) + " at " + std::to_string(a.box.x) +
         "," + std::to_string(a.box.y);
  }
  return s;
}

// -- Between two sections: the tear test (anomalies.h)

namespace {

constexpr int kTearScale = 4;
constexpr int kMinLumenPx = 4 * kTearScale * kTearScale;

// `a` (full-resolution pixels) on quarter-resolution pixels: block centres
// sit at 4 x + 1.5 of the full image.
cv::Matx23d to_quarter(const Affine2& a) {
  constexpr double c = 0.5 * (kTearScale - 1);
  const auto t = [&](int i) { return (a.m[i][2] + c * (a.m[i][0] + a.m[i][1]) - c) / kTearScale; };
  return {a.m[0][0], a.m[0][1], t(0), a.m[1][0], a.m[1][1], t(1)};
}

}  // namespace

cv::Mat quarter_wall(const cv::Mat& mask) {
  cv::Mat q;
  cv::resize(mask, q, cv::Size(mask.cols / kTearScale, mask.rows / kTearScale), 0, 0, cv::INTER_AREA);
  return q;
}

LumenMerge largest_lumen_merge(const cv::Mat& cur_wall, const cv::Mat& prev_wall, const cv::Mat& inside) {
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
  LumenMerge worst;
  for (int c = 1; c < n_cur; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const int lost_px = kBlock * lost[k];
    if (swallowed[k] >= 2 && lost_px > worst.lost_wall_px) worst = {swallowed[k], lost_px};
  }
  return worst;
}

namespace {

// Where each quarter-resolution block centre of this section lies in the
// previous section's quarter image, through both whole maps: this section's
// pixel c is reference pixel r with A_cur^-1 (r + v_cur(r)) = c (r found by
// two fixed-point steps r = A_cur c - v_cur(r): the fields are smooth, their
// gradients well below 1), which the previous section shows at
// A_prev^-1 (r + v_prev(r)). Evaluated on a grid of one point per kStep x
// kStep blocks, at the centres cv::resize interpolates between, so that
// resizing gives every block (a field's control points are 24 px or more
// apart; a wave of 100 px is off by ~1 px between grid points 16 px apart).
void merge_maps(cv::Size size, const Affine2& cur_to_ref, const Affine2& prev_to_ref, const DisplacementField& cur_field,
                const DisplacementField& prev_field, cv::Mat& map_x, cv::Mat& map_y) {
  constexpr int kStep = 4;
  const cv::Size coarse((size.width + kStep - 1) / kStep, (size.height + kStep - 1) / kStep);
  const double sx = static_cast<double>(size.width) / coarse.width, sy = static_cast<double>(size.height) / coarse.height;
  thread_local cv::Mat cx, cy;  // kept, as the maps (the caller's): fresh buffers cost their page faults
  cx.create(coarse, CV_32F);
  cy.create(coarse, CV_32F);
  const Affine2 prev_back = prev_to_ref.inverse();
  constexpr double c = 0.5 * (kTearScale - 1);
  for (int j = 0; j < coarse.height; ++j)
    for (int i = 0; i < coarse.width; ++i) {
      const Point2 block{(i + 0.5) * sx - 0.5, (j + 0.5) * sy - 0.5};
      const Point2 r0 = cur_to_ref.apply({kTearScale * block.x + c, kTearScale * block.y + c});
      Point2 r = r0;
      for (int k = 0; k < 2; ++k) {
        const Point2 v = cur_field.at(r);
        r = {r0.x - v.x, r0.y - v.y};
      }
      const Point2 w = prev_field.at(r);
      const Point2 there = prev_back.apply({r.x + w.x, r.y + w.y});
      cx.at<float>(j, i) = static_cast<float>((there.x - c) / kTearScale);
      cy.at<float>(j, i) = static_cast<float>((there.y - c) / kTearScale);
    }
  cv::resize(cx, map_x, size, 0, 0, cv::INTER_LINEAR);
  cv::resize(cy, map_y, size, 0, 0, cv::INTER_LINEAR);
}

}  // namespace

LumenMerge lumen_merge_as_captured(const cv::Mat& cur_wall, const cv::Mat& prev_wall, const Affine2& cur_to_ref,
                                   const Affine2& prev_to_ref, const DisplacementField* cur_field,
                                   const DisplacementField* prev_field) {
  cv::Mat prev_here, inside;
  const bool fields = (cur_field != nullptr && !cur_field->empty()) || (prev_field != nullptr && !prev_field->empty());
  if (fields) {
    const DisplacementField none;
    thread_local cv::Mat map_x, map_y, inside_y;
    merge_maps(cur_wall.size(), cur_to_ref, prev_to_ref, cur_field != nullptr ? *cur_field : none,
               prev_field != nullptr ? *prev_field : none, map_x, map_y);
    cv::remap(prev_wall, prev_here, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(255));
    // Inside where all four pixels interpolated from are (as the affine path's warp of `all`).
    cv::inRange(map_x, 0.0, prev_wall.cols - 1.0, inside);
    cv::inRange(map_y, 0.0, prev_wall.rows - 1.0, inside_y);
    cv::bitwise_and(inside, inside_y, inside);
  } else {
    const cv::Matx23d prev_to_cur = to_quarter(cur_to_ref.inverse() * prev_to_ref);
    cv::warpAffine(prev_wall, prev_here, prev_to_cur, cur_wall.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(255));
    // Where the previous image reaches, with a block's margin for the resampling.
    const cv::Mat all(prev_wall.size(), CV_8U, cv::Scalar(255));
    cv::warpAffine(all, inside, prev_to_cur, cur_wall.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  inside = inside == 255;
  return largest_lumen_merge(cur_wall, prev_here, inside);
}

int largest_disagreement_px(const cv::Mat& mask, const cv::Mat& previous_mask, const cv::Mat& common) {
  // At 1/4 resolution: a 9 px opening there removes the thin slivers that
  // every wall edge contributes, and costs 1/16 of full size.
  cv::Mat differ, small;
  cv::bitwise_xor(mask, previous_mask, differ);
  cv::bitwise_and(differ, common, differ);
  cv::resize(differ, small, cv::Size(differ.cols / 4, differ.rows / 4), 0, 0, cv::INTER_AREA);
  small = small > 127;
  cv::morphologyEx(small, small, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  cv::Mat cc, stats, centroids;
  const int n = cv::connectedComponentsWithStats(small, cc, stats, centroids, 8, CV_32S);
  int largest = 0;
  for (int c = 1; c < n; ++c) largest = std::max(largest, 16 * stats.at<int>(c, cv::CC_STAT_AREA));
  return largest;
}

}  // namespace wood3d::pipeline
