// SPDX-License-Identifier: AGPL-3.0-or-later
#include "phase_correlation.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace wood3d::pipeline {

PhaseCorrelator::PhaseCorrelator(const cv::Mat& fixed) {
  cv::createHanningWindow(window_, fixed.size(), CV_32F);
  fixed_spectrum_ = spectrum(fixed);
}

cv::Mat PhaseCorrelator::spectrum(const cv::Mat& image) const {
  // Remove the mean first so the window does not print its own shape on
  // the spectrum.
  cv::Mat centred = image - cv::mean(image)[0];
  cv::Mat windowed = centred.mul(window_);
  cv::Mat out;
  cv::dft(windowed, out, cv::DFT_COMPLEX_OUTPUT);
  return out;
}

std::vector<CorrelationPeak> PhaseCorrelator::peaks(const cv::Mat& moving, int count) const {
  const cv::Mat m = spectrum(moving);
  cv::Mat cross;
  cv::mulSpectrums(fixed_spectrum_, m, cross, 0, /*conjB=*/true);
  // Normalise to unit magnitude: only the phase (the shift) is left.
  std::vector<cv::Mat> parts;
  cv::split(cross, parts);
  cv::Mat mag;
  cv::magnitude(parts[0], parts[1], mag);
  mag += 1e-9f;
  parts[0] /= mag;
  parts[1] /= mag;
  cv::merge(parts, cross);
  cv::Mat surface;
  cv::idft(cross, surface, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);

  const int w = surface.cols, h = surface.rows;
  std::vector<CorrelationPeak> out;
  cv::Mat work = surface.clone();
  for (int n = 0; n < count; ++n) {
    cv::Point at;
    double value;
    cv::minMaxLoc(work, nullptr, &value, nullptr, &at);
    if (value <= 0) break;
    // Centroid of the 3x3 neighbourhood (wrapping), on the original surface.
    double sx = 0, sy = 0, sw = 0;
    for (int j = -1; j <= 1; ++j)
      for (int i = -1; i <= 1; ++i) {
        const float v = surface.at<float>((at.y + j + h) % h, (at.x + i + w) % w);
        if (v <= 0) continue;
        sx += i * v, sy += j * v, sw += v;
      }
    double px = at.x + (sw > 0 ? sx / sw : 0), py = at.y + (sw > 0 ? sy / sw : 0);
    if (px > w / 2.0) px -= w;
    if (py > h / 2.0) py -= h;
    out.push_back({px, py, value});
    // Suppress this peak's neighbourhood before looking for the next.
    for (int j = -3; j <= 3; ++j)
      for (int i = -3; i <= 3; ++i) work.at<float>((at.y + j + h) % h, (at.x + i + w) % w) = 0;
  }
  return out;
}

}  // namespace wood3d::pipeline
