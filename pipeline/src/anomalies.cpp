// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/pipeline/anomalies.h"

#include <algorithm>
#include <cmath>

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

std::vector<Anomaly> AnomalyDetector::find(const cv::Mat& rgb, const cv::Mat& log_background,
                                           const std::array<float, 3>& stain, double input_gamma) const {
  Scratch& k = scratch_;
  cv::Mat& half = k.half;
  cv::Mat& background = k.background;
  cv::resize(rgb, half, cv::Size(rgb.cols / kShrink, rgb.rows / kShrink), 0, 0, cv::INTER_AREA);
  cv::resize(log_background, background, half.size(), 0, 0, cv::INTER_LINEAR);

  // The neutral direction: (1,1,1) with its stain component removed.
  std::array<float, 3> neutral{1.0f, 1.0f, 1.0f};
  const float along = stain[0] + stain[1] + stain[2];
  float n2 = 0;
  for (std::size_t c = 0; c < 3; ++c) {
    neutral[c] -= along * stain[c];
    n2 += neutral[c] * neutral[c];
  }
  if (n2 < 1e-6f) return {};  // a grey stain: nothing to tell dust from wood by
  for (float& v : neutral) v /= std::sqrt(n2);

  // Encoded values are linear light to the power gamma: dividing the log by
  // gamma gives the optical density of the specimen.
  const float inv_gamma = static_cast<float>(1.0 / std::max(0.05, input_gamma));
  std::array<float, 256> nlog{};
  for (int v = 0; v < 256; ++v) nlog[static_cast<std::size_t>(v)] = -std::log(std::max(0.5f, static_cast<float>(v)));
  cv::Mat& stain_od = k.stain_od;
  cv::Mat& neutral_od = k.neutral_od;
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

  // The typical single wall: median stain density of what Otsu calls wall.
  std::vector<float>& samples = k.samples;
  samples.clear();
  samples.reserve(stain_od.total() / 4 + 1);
  for (int y = 0; y < stain_od.rows; y += 2) {
    const auto* s = stain_od.ptr<float>(y);
    for (int x = 0; x < stain_od.cols; x += 2) samples.push_back(s[x]);
  }
  const float top = *std::max_element(samples.begin(), samples.end());
  if (!(top > 0)) return {};
  const double split = otsu_threshold(samples, 0.0, top, 256);
  std::vector<float>& walls = k.walls;
  walls.clear();
  for (float v : samples)
    if (v > split) walls.push_back(v);
  if (walls.empty()) return {};
  std::nth_element(walls.begin(), walls.begin() + static_cast<std::ptrdiff_t>(walls.size() / 2), walls.end());
  const double wall = walls[walls.size() / 2];

  cv::Mat& opaque = k.opaque;
  cv::Mat& dense = k.dense;
  cv::Mat& near_opaque = k.near_opaque;
  cv::compare(neutral_od, config_.opaque_od, opaque, cv::CMP_GT);
  cv::compare(stain_od, config_.double_layer_ratio * wall, dense, cv::CMP_GT);
  // Dust is dense along the stain vector too: a double layer is dense
  // wood, away from anything opaque.
  cv::dilate(opaque, near_opaque, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  cv::subtract(dense, near_opaque, dense);  // saturating: dense and not near opaque

  // Opaque things are kept as they are: a bubble's rim is only a few
  // pixels wide. Double layers are opened first (the noise of the darkest
  // walls leaves single pixels), and a fold shows as many pieces, one
  // wherever a wall of the flap lies over a wall of the section, along a
  // band: they are one finding.
  std::vector<Anomaly> out = regions(opaque, AnomalyKind::kOpaque, config_.min_opaque_px);
  cv::morphologyEx(dense, dense, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  const std::vector<Anomaly> pieces = regions(dense, AnomalyKind::kDoubleLayer, config_.min_double_layer_px);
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

}  // namespace wood3d::pipeline
