// SPDX-License-Identifier: AGPL-3.0-or-later
#include "preview_hub.h"

#include <algorithm>
#include <exception>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "wood3d/base/log.h"

namespace wood3d::daemon {

PreviewHub::~PreviewHub() { close(); }

bool PreviewHub::wanted() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return watchers_ > 0 && !closed_;
}

void PreviewHub::offer(ImageU8 rgb, std::int64_t captured_unix_ms) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return;
  waiting_ = std::move(rgb);
  waiting_time_ = captured_unix_ms;
  if (!encoder_.joinable()) encoder_ = std::thread([this] { encode_loop(); });
  changed_.notify_all();
}

std::optional<PreviewHub::Jpeg> PreviewHub::wait_newer(std::uint64_t seq, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, timeout, [&] { return closed_ || latest_.seq > seq; });
  if (closed_ || latest_.seq <= seq) return std::nullopt;
  return latest_;
}

std::shared_ptr<void> PreviewHub::watch() {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (closed_ || watchers_ >= kMaxPreviewViewers) return nullptr;
  ++watchers_;
  // Not null (it points at the hub, which it does not own), so that a
  // holder can test it.
  return std::shared_ptr<void>(static_cast<void*>(this), [this](void*) {
    const std::lock_guard<std::mutex> l(mutex_);
    --watchers_;
  });
}

int PreviewHub::watchers() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return watchers_;
}

std::uint64_t PreviewHub::frames() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return latest_.seq;
}

bool PreviewHub::closed() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

void PreviewHub::close() {
  std::thread encoder;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    changed_.notify_all();
    encoder = std::move(encoder_);
  }
  if (encoder.joinable()) encoder.join();
}

namespace {

// At most 640 px wide (area-averaged), RGB to OpenCV's BGR, JPEG quality 85.
std::string encode(const ImageU8& rgb) {
  const cv::Mat full(rgb.height, rgb.width, CV_8UC3, const_cast<std::uint8_t*>(rgb.row(0)), rgb.row_bytes());
  cv::Mat small;
  const int width = std::min(640, rgb.width);
  cv::resize(full, small, cv::Size(width, std::max(1, rgb.height * width / rgb.width)), 0, 0, cv::INTER_AREA);
  cv::cvtColor(small, small, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> out;
  cv::imencode(".jpg", small, out, {cv::IMWRITE_JPEG_QUALITY, 85});
  return std::string(out.begin(), out.end());
}

}  // namespace

void PreviewHub::encode_loop() {
  while (true) {
    ImageU8 rgb;
    std::int64_t captured = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return closed_ || waiting_.has_value(); });
      if (closed_) return;
      rgb = std::move(*waiting_);
      captured = waiting_time_;
      waiting_.reset();
    }
    if (rgb.channels != 3 || rgb.width <= 0 || rgb.height <= 0) continue;
    // OpenCV's exceptions stop here: a frame that cannot be encoded is not shown.
    std::shared_ptr<const std::string> jpeg;
    try {
      jpeg = std::make_shared<const std::string>(encode(rgb));
    } catch (const std::exception& e) {
      log_warning("preview", std::string("a viewfinder frame could not be encoded: ") + e.what());
      continue;
    }
    const std::lock_guard<std::mutex> lock(mutex_);
    latest_ = {latest_.seq + 1, std::move(jpeg), captured};
    changed_.notify_all();
  }
}

}  // namespace wood3d::daemon
