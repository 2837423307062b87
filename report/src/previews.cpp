// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/report/previews.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "wood3d/pipeline/colour.h"
#include "wood3d/pipeline/threshold.h"

namespace wood3d::report {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kMaxPreviewSide = 1600;  // larger sections are shown scaled down
const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kInk(40, 40, 40), kGrid(225, 225, 225);
const cv::Scalar kConfidence(31, 119, 180), kThreshold(230, 110, 10), kRawThreshold(250, 190, 130);
const cv::Scalar kFailed(214, 39, 40), kLow(240, 170, 0);

Status opencv_error(const char* what, const cv::Exception& e) {
  return internal_error(std::string(what) + ": OpenCV: " + e.what());
}

std::string format(const char* fmt, double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

cv::Mat fit_for_preview(const cv::Mat& img) {
  const int side = std::max(img.cols, img.rows);
  if (side <= kMaxPreviewSide) return img;
  cv::Mat small;
  const double f = static_cast<double>(kMaxPreviewSide) / side;
  cv::resize(img, small, cv::Size(), f, f, cv::INTER_AREA);
  return small;
}

// The image with a dark strip below holding `lines`, in a font sized to fit.
cv::Mat with_caption(const cv::Mat& img, const std::vector<std::string>& lines) {
  if (lines.empty()) return img;
  double scale = std::clamp(img.cols / 1200.0, 0.4, 0.7);
  for (const std::string& l : lines) {
    int base = 0;
    const cv::Size s = cv::getTextSize(l, kFont, scale, 1, &base);
    if (s.width > img.cols - 12) scale *= static_cast<double>(img.cols - 12) / s.width;
  }
  const int line_h = static_cast<int>(std::ceil(30 * scale)) + 4;
  cv::Mat out(img.rows + line_h * static_cast<int>(lines.size()) + 6, img.cols, CV_8UC3, cv::Scalar(30, 30, 30));
  img.copyTo(out(cv::Rect(0, 0, img.cols, img.rows)));
  for (std::size_t i = 0; i < lines.size(); ++i)
    cv::putText(out, lines[i], cv::Point(6, img.rows + line_h * static_cast<int>(i + 1)), kFont, scale, kWhite, 1,
                cv::LINE_AA);
  return out;
}

// Text turned 90 degrees anticlockwise (a y-axis label), centred on `centre`.
void put_vertical(cv::Mat& img, const std::string& text, cv::Point centre, double scale, const cv::Scalar& colour) {
  int base = 0;
  const cv::Size s = cv::getTextSize(text, kFont, scale, 1, &base);
  cv::Mat t(s.height + base + 4, s.width + 4, CV_8UC3, kWhite);
  cv::putText(t, text, cv::Point(2, s.height + 2), kFont, scale, colour, 1, cv::LINE_AA);
  cv::Mat r;
  cv::rotate(t, r, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect want(centre.x - r.cols / 2, centre.y - r.rows / 2, r.cols, r.rows);
  const cv::Rect dst = want & cv::Rect(0, 0, img.cols, img.rows);
  if (dst.empty()) return;
  r(cv::Rect(dst.x - want.x, dst.y - want.y, dst.width, dst.height)).copyTo(img(dst));
}

void put_text(cv::Mat& img, const std::string& text, cv::Point at, double scale, const cv::Scalar& colour,
              int align = -1) {  // -1 left, 0 centre, 1 right of `at`
  int base = 0;
  const cv::Size s = cv::getTextSize(text, kFont, scale, 1, &base);
  const int x = align < 0 ? at.x : align == 0 ? at.x - s.width / 2 : at.x - s.width;
  cv::putText(img, text, cv::Point(x, at.y + s.height / 2), kFont, scale, colour, 1, cv::LINE_AA);
}

void dashed_hline(cv::Mat& img, int x0, int x1, int y, const cv::Scalar& colour) {
  for (int x = x0; x < x1; x += 12) cv::line(img, {x, y}, {std::min(x + 6, x1), y}, colour, 1, cv::LINE_AA);
}

// 1, 2 or 5 times a power of ten, at least `raw`.
double nice_step(double raw) {
  if (raw <= 1) return 1;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

cv::Scalar label_colour(int label) {
  static const std::array<cv::Scalar, 10> palette = {
      cv::Scalar(0, 255, 255), cv::Scalar(255, 255, 0), cv::Scalar(255, 0, 255), cv::Scalar(0, 255, 0),
      cv::Scalar(255, 128, 0), cv::Scalar(64, 160, 255), cv::Scalar(255, 64, 128), cv::Scalar(160, 255, 64),
      cv::Scalar(255, 255, 255), cv::Scalar(255, 200, 64)};
  return palette[static_cast<std::size_t>(label < 0 ? -label : label) % palette.size()];
}

}  // namespace

ImageU8 image_from_mat(const cv::Mat& m) {
  ImageU8 out(m.cols, m.rows, m.channels());
  for (int y = 0; y < m.rows; ++y) std::memcpy(out.row(y), m.ptr(y), out.row_bytes());
  return out;
}

Result<WallPair> as_captured_walls(const cv::Mat& rgb_first, double threshold_first, const cv::Mat& rgb_second,
                                   double threshold_second, const pipeline::PipelineConfig& config) {
  try {
    pipeline::ColourNormaliser colour(config.colour, config.input_gamma);
    const pipeline::Thresholder threshold(config.threshold);
    WallPair out;
    out.first = threshold.apply_fixed(colour.apply(rgb_first).density, threshold_first);
    out.second = threshold.apply_fixed(colour.apply(rgb_second).density, threshold_second);
    return out;
  } catch (const cv::Exception& e) {
    return opencv_error("as-captured masks", e);
  }
}

Result<cv::Mat> common_coverage(cv::Size image_size, const Affine2& first_to_reference,
                                const Affine2& second_to_reference, const cv::Rect& roi) {
  try {
    const cv::Mat ones(image_size, CV_8UC1, cv::Scalar(255));
    cv::Mat both;
    for (const Affine2* a : {&first_to_reference, &second_to_reference}) {
      const cv::Matx23d m(a->m[0][0], a->m[0][1], a->m[0][2], a->m[1][0], a->m[1][1], a->m[1][2]);
      cv::Mat covered;
      cv::warpAffine(ones, covered, m, image_size, cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
      both = both.empty() ? covered : (both & covered);
    }
    return cv::Mat(both(roi & cv::Rect(cv::Point(0, 0), image_size)).clone());
  } catch (const cv::Exception& e) {
    return opencv_error("coverage", e);
  }
}

double wall_iou(const cv::Mat& a, const cv::Mat& b, const cv::Mat& within) {
  try {
    cv::Mat both, either;
    cv::bitwise_and(a, b, both, within);
    cv::bitwise_or(a, b, either, within);
    const int u = cv::countNonZero(either);
    return u == 0 ? 1.0 : static_cast<double>(cv::countNonZero(both)) / u;
  } catch (const cv::Exception&) {
    return std::nan("");
  }
}

Result<ImageU8> overlay_image(const cv::Mat& walls_first, const cv::Mat& walls_second, const cv::Mat& covered,
                              const std::vector<std::string>& caption) {
  try {
    if (walls_first.size() != walls_second.size() || walls_first.type() != CV_8UC1 || walls_second.type() != CV_8UC1 ||
        (!covered.empty() && covered.size() != walls_first.size()))
      return invalid_argument("overlay: two 8-bit masks of one size are needed");
    // R and B from the first section, G from the second.
    cv::Mat rgb;
    cv::merge(std::vector<cv::Mat>{walls_first, walls_second, walls_first}, rgb);
    if (!covered.empty()) rgb.setTo(cv::Scalar(90, 90, 90), covered == 0);
    return image_from_mat(with_caption(fit_for_preview(rgb), caption));
  } catch (const cv::Exception& e) {
    return opencv_error("overlay preview", e);
  }
}

Result<ImageU8> segmentation_image(const cv::Mat& registered_rgb, const cv::Rect& roi, cv::Size mask_size,
                                   const std::vector<pipeline::LumenContour>& contours,
                                   const std::vector<std::string>& caption) {
  try {
    if (registered_rgb.empty() || registered_rgb.type() != CV_8UC3)
      return invalid_argument("segmentation preview: no registered RGB section");
    cv::Mat img = registered_rgb.clone();
    // Contours are in mask pixels; the mask covers the ROI (possibly at another scale).
    const double sx = mask_size.width > 0 ? static_cast<double>(roi.width) / mask_size.width : 1.0;
    const double sy = mask_size.height > 0 ? static_cast<double>(roi.height) / mask_size.height : 1.0;
    const int thickness = std::max(1, std::max(img.cols, img.rows) / 800);
    std::vector<std::vector<cv::Point>> one(1);
    for (const pipeline::LumenContour& c : contours) {
      one[0].clear();
      for (const cv::Point& p : c.points)
        one[0].emplace_back(roi.x + static_cast<int>(std::lround(p.x * sx)), roi.y + static_cast<int>(std::lround(p.y * sy)));
      cv::polylines(img, one, true, label_colour(c.label), thickness, cv::LINE_8);
    }
    cv::rectangle(img, roi, cv::Scalar(255, 220, 0), thickness + 1);
    return image_from_mat(with_caption(fit_for_preview(img), caption));
  } catch (const cv::Exception& e) {
    return opencv_error("segmentation preview", e);
  }
}

Result<ImageU8> field_image(const pipeline::DisplacementField& field, double scale_px,
                            const std::vector<std::string>& caption) {
  if (field.empty()) return invalid_argument("field preview: the section has no field");
  try {
    // At a quarter of the frame: the field is smooth over tens of pixels.
    constexpr int kStep = 4;
    const int w = field.width() / kStep, h = field.height() / kStep;
    cv::Mat magnitude(h, w, CV_8U);
    const double limit = scale_px > 0 ? scale_px : 1.0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const Point2 v = field.at({x * static_cast<double>(kStep), y * static_cast<double>(kStep)});
        magnitude.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(255.0 * std::hypot(v.x, v.y) / limit);
      }
    cv::Mat bgr, rgb;
    cv::applyColorMap(magnitude, bgr, cv::COLORMAP_VIRIDIS);
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    constexpr int kArrowGrid = 16;  // preview pixels: every 64 frame pixels
    for (int y = kArrowGrid / 2; y < h; y += kArrowGrid)
      for (int x = kArrowGrid / 2; x < w; x += kArrowGrid) {
        const Point2 v = field.at({x * static_cast<double>(kStep), y * static_cast<double>(kStep)});
        const cv::Point tip(x + static_cast<int>(std::lround(10.0 * v.x / kStep)), y + static_cast<int>(std::lround(10.0 * v.y / kStep)));
        cv::arrowedLine(rgb, cv::Point(x, y), tip, kWhite, 1, cv::LINE_AA, 0, 0.25);
      }
    return image_from_mat(with_caption(rgb, caption));
  } catch (const cv::Exception& e) {
    return opencv_error("field preview", e);
  }
}

namespace {

// The stack plot's frame and its three scales: sections along x, confidence
// (0..1) on the left, the thresholds' range (padded) on the right.
struct StackAxes {
  static constexpr int kW = 960, kH = 480, kLeft = 84, kRight = 96, kTop = 64, kBottom = 64;

  explicit StackAxes(const std::vector<StackPoint>& points)
      : n(static_cast<int>(points.size())), x_max(std::max(1, n - 1)) {
    for (const StackPoint& p : points)
      for (double t : {p.threshold, p.raw_threshold})
        if (std::isfinite(t)) t_lo = std::min(t_lo, t), t_hi = std::max(t_hi, t);
    if (!std::isfinite(t_lo)) t_lo = 0, t_hi = 1;
    const double pad = t_hi - t_lo > 1e-9 ? 0.08 * (t_hi - t_lo) : std::max(0.05 * std::fabs(t_hi), 0.01);
    t_lo -= pad, t_hi += pad;
  }
  int x(double i) const { return static_cast<int>(std::lround(plot.x + i / x_max * plot.width)); }
  int y_confidence(double c) const {
    return static_cast<int>(std::lround(plot.y + plot.height * (1.0 - std::clamp(c, 0.0, 1.0))));
  }
  int y_threshold(double t) const {
    return static_cast<int>(std::lround(plot.y + plot.height * (1.0 - (t - t_lo) / (t_hi - t_lo))));
  }

  const cv::Rect plot{kLeft, kTop, kW - kLeft - kRight, kH - kTop - kBottom};
  const int n;
  const double x_max;
  double t_lo = INFINITY, t_hi = -INFINITY;
};

// The failed section's mark: an X.
void draw_cross(cv::Mat& img, cv::Point at) {
  cv::line(img, at + cv::Point(-5, -5), at + cv::Point(5, 5), kFailed, 2, cv::LINE_AA);
  cv::line(img, at + cv::Point(-5, 5), at + cv::Point(5, -5), kFailed, 2, cv::LINE_AA);
}

// Grid, ticks and tick labels: confidence left, threshold right, sections
// below; the verdicts' confidence limits dashed.
void draw_axes(cv::Mat& img, const StackAxes& a, double low_confidence, double failed_confidence) {
  const cv::Rect& plot = a.plot;
  const double tick_scale = 0.42;
  for (int i = 0; i <= 4; ++i) {
    const double c = 0.25 * i;
    const int y = a.y_confidence(c);
    cv::line(img, {plot.x, y}, {plot.x + plot.width, y}, kGrid, 1);
    cv::line(img, {plot.x - 5, y}, {plot.x, y}, kInk, 1);
    put_text(img, format("%.2f", c), {plot.x - 8, y}, tick_scale, kConfidence, 1);
    const double t = a.t_lo + (a.t_hi - a.t_lo) * i / 4.0;
    const int yt = a.y_threshold(t);
    cv::line(img, {plot.x + plot.width, yt}, {plot.x + plot.width + 5, yt}, kInk, 1);
    put_text(img, format("%.3g", t), {plot.x + plot.width + 8, yt}, tick_scale, kThreshold, -1);
  }
  const double x_step = nice_step(a.x_max / 10.0);
  for (double i = 0; i <= a.x_max + 1e-9; i += x_step) {
    const int x = a.x(i);
    cv::line(img, {x, plot.y + plot.height}, {x, plot.y + plot.height + 5}, kInk, 1);
    put_text(img, format("%.0f", i), {x, plot.y + plot.height + 16}, tick_scale, kInk, 0);
  }
  dashed_hline(img, plot.x, plot.x + plot.width, a.y_confidence(low_confidence), kLow);
  dashed_hline(img, plot.x, plot.x + plot.width, a.y_confidence(failed_confidence), kFailed);
  put_text(img, "low", {plot.x + 4, a.y_confidence(low_confidence) - 8}, 0.38, kLow);
  put_text(img, "failed", {plot.x + 4, a.y_confidence(failed_confidence) - 8}, 0.38, kFailed);
}

// The curves (a single section is a dot), the failed and low-confidence
// sections marked on the confidence curve.
void draw_curves(cv::Mat& img, const StackAxes& a, const std::vector<StackPoint>& points) {
  const int n = a.n;
  auto curve = [&](auto value, auto y_of, const cv::Scalar& colour, int thickness) {
    std::vector<cv::Point> pts;
    for (int i = 0; i < n; ++i) pts.emplace_back(a.x(i), y_of(value(points[static_cast<std::size_t>(i)])));
    if (n == 1) cv::circle(img, pts[0], thickness + 2, colour, cv::FILLED, cv::LINE_AA);
    else cv::polylines(img, std::vector<std::vector<cv::Point>>{pts}, false, colour, thickness, cv::LINE_AA);
  };
  auto y_threshold = [&](double t) { return a.y_threshold(t); };
  auto y_confidence = [&](double c) { return a.y_confidence(c); };
  curve([](const StackPoint& p) { return p.raw_threshold; }, y_threshold, kRawThreshold, 1);
  curve([](const StackPoint& p) { return p.threshold; }, y_threshold, kThreshold, 2);
  curve([](const StackPoint& p) { return p.confidence; }, y_confidence, kConfidence, 2);
  for (int i = 0; i < n; ++i) {
    const StackPoint& p = points[static_cast<std::size_t>(i)];
    const cv::Point at(a.x(i), a.y_confidence(p.confidence));
    if (p.verdict == pipeline::Verdict::kFailed) draw_cross(img, at);
    else if (p.verdict == pipeline::Verdict::kLowConfidence) cv::circle(img, at, 5, kLow, 2, cv::LINE_AA);
  }
}

// Title, axis labels and the legend along the top.
void draw_titles(cv::Mat& img, const StackAxes& a, const std::string& threshold_label) {
  const cv::Rect& plot = a.plot;
  const int kW = StackAxes::kW, kH = StackAxes::kH;
  put_text(img, "Registration confidence and threshold over " + std::to_string(a.n) + " section" + (a.n == 1 ? "" : "s"),
           {kW / 2, 22}, 0.62, kInk, 0);
  put_text(img, "section (push index)", {plot.x + plot.width / 2, kH - 20}, 0.5, kInk, 0);
  put_vertical(img, "confidence", {24, plot.y + plot.height / 2}, 0.5, kConfidence);
  put_vertical(img, threshold_label, {kW - 20, plot.y + plot.height / 2}, 0.5, kThreshold);
  int lx = plot.x + 8;
  const int ly = StackAxes::kTop - 18;
  auto legend = [&](const std::string& name, const cv::Scalar& colour, int thickness) {
    cv::line(img, {lx, ly}, {lx + 22, ly}, colour, thickness, cv::LINE_AA);
    put_text(img, name, {lx + 28, ly}, 0.42, kInk);
    int base = 0;
    lx += 28 + cv::getTextSize(name, kFont, 0.42, 1, &base).width + 22;
  };
  legend("confidence", kConfidence, 2);
  legend("threshold used", kThreshold, 2);
  legend("section's own threshold", kRawThreshold, 1);
  draw_cross(img, {lx + 6, ly});
  put_text(img, "failed", {lx + 18, ly}, 0.42, kInk);
  int base = 0;
  lx += 18 + cv::getTextSize("failed", kFont, 0.42, 1, &base).width + 16;
  cv::circle(img, {lx + 6, ly}, 5, kLow, 2, cv::LINE_AA);
  put_text(img, "low confidence", {lx + 18, ly}, 0.42, kInk);
}

}  // namespace

Result<ImageU8> stack_plot_image(const std::vector<StackPoint>& points, double low_confidence,
                                 double failed_confidence, const std::string& threshold_label) {
  if (points.empty()) return invalid_argument("stack plot: no sections");
  try {
    const StackAxes axes(points);
    cv::Mat img(StackAxes::kH, StackAxes::kW, CV_8UC3, kWhite);
    draw_axes(img, axes, low_confidence, failed_confidence);
    draw_curves(img, axes, points);
    cv::rectangle(img, axes.plot, kInk, 1);
    draw_titles(img, axes, threshold_label);
    return image_from_mat(img);
  } catch (const cv::Exception& e) {
    return opencv_error("stack plot", e);
  }
}

}  // namespace wood3d::report
