// SPDX-License-Identifier: AGPL-3.0-or-later
// The V4L2 backend's control mapping and pixel conversion, against values
// worked out by hand.

#include "wood3d/hal/v4l2/v4l2_mapping.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace wood3d::hal::v4l2 {
namespace {

TEST(V4l2Mapping, TheTableIExposureIs2486UnitsAppliedAs248600Us) {
  const ControlRange microscope{1, 10000, 1, 156};
  const Mapped m = map_exposure_us(248640, microscope);
  EXPECT_EQ(m.value, 2486);
  EXPECT_DOUBLE_EQ(m.applied, 248600.0);  // 40 µs short: recorded in the metadata
  EXPECT_FALSE(m.clamped);
  // Many webcams stop at 2047 units: they cannot hold Table I's exposure,
  // and the mapping says so instead of pretending.
  const ControlRange webcam{3, 2047, 1, 250};
  const Mapped over = map_exposure_us(248640, webcam);
  EXPECT_EQ(over.value, 2047);
  EXPECT_DOUBLE_EQ(over.applied, 204700.0);
  EXPECT_TRUE(over.clamped);
}

TEST(V4l2Mapping, FactorsAreRelativeToTheDefaultAndSnapToTheStep) {
  const ControlRange gamma{72, 500, 1, 100};  // default 100 = gamma 1.0
  const Mapped g = map_factor(0.6, gamma);
  EXPECT_EQ(g.value, 72);  // 60 is below the range: clamped to 72
  EXPECT_TRUE(g.clamped);
  EXPECT_DOUBLE_EQ(g.applied, 0.72);
  const ControlRange saturation{0, 128, 4, 64};
  const Mapped s = map_factor(1.5, saturation);
  EXPECT_EQ(s.value, 96);
  EXPECT_DOUBLE_EQ(s.applied, 1.5);
  const Mapped odd = map_factor(1.03, saturation);  // 65.9 -> 64 on the step-4 grid
  EXPECT_EQ(odd.value, 64);
}

TEST(V4l2Mapping, BrightnessPercentSpreadsOverTheRange) {
  const ControlRange b{-64, 64, 1, 0};
  const Mapped m = map_percent(90, b);
  EXPECT_EQ(m.value, 51);  // -64 + 0.9 * 128 = 51.2
  EXPECT_NEAR(m.applied, 89.84, 0.01);
}

TEST(V4l2Conversion, YuyvGreyAndPrimariesComeOutAsBt601Says) {
  // Two pixel pairs: black/white (Y 16 and 235, no chroma), then a red pair
  // (Y 81, U 90, V 240: BT.601 limited-range red).
  const std::vector<std::uint8_t> yuyv = {16, 128, 235, 128, 81, 90, 81, 240};
  ImageU8 rgb;
  ASSERT_TRUE(yuyv_to_rgb(yuyv.data(), yuyv.size(), 4, 1, 8, &rgb).is_ok());
  const std::uint8_t* p = rgb.row(0);
  EXPECT_EQ(p[0], 0);
  EXPECT_EQ(p[1], 0);
  EXPECT_EQ(p[2], 0);
  EXPECT_EQ(p[3], 255);
  EXPECT_EQ(p[4], 255);
  EXPECT_EQ(p[5], 255);
  EXPECT_GE(p[6], 250);  // red
  EXPECT_LE(p[7], 4);
  EXPECT_LE(p[8], 4);
}

TEST(V4l2Conversion, StrideIsHonouredAndAShortBufferIsCorrupt) {
  // 2x2 RGB24 with 8 bytes per line (2 bytes of padding).
  const std::vector<std::uint8_t> data = {1, 2, 3, 4, 5, 6, 99, 99, 7, 8, 9, 10, 11, 12};
  ImageU8 rgb;
  ASSERT_TRUE(rgb24_to_rgb(data.data(), data.size(), 2, 2, 8, &rgb).is_ok());
  EXPECT_EQ(rgb.row(1)[0], 7);
  EXPECT_EQ(rgb.row(1)[5], 12);
  const Status short_buffer = rgb24_to_rgb(data.data(), 10, 2, 2, 8, &rgb);
  EXPECT_EQ(short_buffer.code(), ErrorCode::kCorrupt);
  EXPECT_NE(short_buffer.message().find("too short"), std::string::npos);
  const std::vector<std::uint8_t> yuyv(12, 128);
  EXPECT_EQ(yuyv_to_rgb(yuyv.data(), yuyv.size(), 3, 1, 6, &rgb).code(), ErrorCode::kInvalidArgument);  // odd width
}

}  // namespace
}  // namespace wood3d::hal::v4l2

#include "wood3d/hal/v4l2/v4l2_camera.h"

#include <filesystem>

namespace wood3d::hal::v4l2 {
namespace {

// A JPEG of a smooth pattern as a camera's MJPEG frame (OpenCV's encoder,
// standard Huffman tables), and the pattern itself.
std::vector<std::uint8_t> test_jpeg(int w, int h, cv::Mat* pattern) {
  cv::Mat bgr(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(40 + 2 * x), static_cast<std::uint8_t>(30 + 3 * y),
                                          static_cast<std::uint8_t>(200 - x - y));
  *pattern = bgr;
  std::vector<std::uint8_t> jpeg;
  cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
  return jpeg;
}

// The largest and mean |difference| between our RGB and the BGR pattern.
std::pair<int, double> difference(const ImageU8& rgb, const cv::Mat& bgr) {
  int worst = 0;
  double sum = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        const int d = std::abs(int(rgb.row(y)[3 * x + c]) - int(bgr.at<cv::Vec3b>(y, x)[2 - c]));
        worst = std::max(worst, d);
        sum += d;
      }
  return {worst, sum / (bgr.rows * bgr.cols * 3.0)};
}

TEST(V4l2Conversion, MjpegDecodesToRgbWithinJpegError) {
  cv::Mat pattern;
  const auto jpeg = test_jpeg(64, 48, &pattern);
  ImageU8 out;
  ASSERT_TRUE(mjpeg_to_rgb(jpeg.data(), jpeg.size(), 64, 48, &out)) << "decode";
  const auto [worst, mean] = difference(out, pattern);
  EXPECT_LE(worst, 12);
  EXPECT_LE(mean, 1.5);
}

TEST(V4l2Conversion, MjpegWithoutHuffmanTablesUsesTheStandardOnes) {
  // UVC cameras leave the DHT segments out; strip them and expect the same pixels.
  cv::Mat pattern;
  const auto jpeg = test_jpeg(64, 48, &pattern);
  std::vector<std::uint8_t> stripped;
  std::size_t i = 0;
  int removed = 0;
  while (i + 3 < jpeg.size()) {
    if (jpeg[i] == 0xFF && jpeg[i + 1] == 0xC4) {  // DHT: skip its length
      i += 2 + (static_cast<std::size_t>(jpeg[i + 2]) << 8 | jpeg[i + 3]);
      ++removed;
      continue;
    }
    if (jpeg[i] == 0xFF && jpeg[i + 1] == 0xDA) break;  // start of scan: the rest is data
    stripped.push_back(jpeg[i++]);
  }
  stripped.insert(stripped.end(), jpeg.begin() + static_cast<std::ptrdiff_t>(i), jpeg.end());
  ASSERT_GT(removed, 0);
  ImageU8 with, without;
  ASSERT_TRUE(mjpeg_to_rgb(jpeg.data(), jpeg.size(), 64, 48, &with));
  ASSERT_TRUE(mjpeg_to_rgb(stripped.data(), stripped.size(), 64, 48, &without));
  for (int y = 0; y < 48; ++y) ASSERT_EQ(0, std::memcmp(with.row(y), without.row(y), 64 * 3)) << "row " << y;
}

TEST(V4l2Conversion, CorruptOrMisSizedMjpegIsAnErrorNotACrash) {
  cv::Mat pattern;
  const auto jpeg = test_jpeg(64, 48, &pattern);
  ImageU8 out;
  const Status truncated = mjpeg_to_rgb(jpeg.data(), jpeg.size() / 2, 64, 48, &out);
  EXPECT_EQ(truncated.code(), ErrorCode::kCorrupt) << truncated.to_string();
  std::vector<std::uint8_t> garbage(500, 0x55);
  garbage[0] = 0xFF;
  garbage[1] = 0xD8;
  const Status bad = mjpeg_to_rgb(garbage.data(), garbage.size(), 64, 48, &out);
  EXPECT_EQ(bad.code(), ErrorCode::kCorrupt) << bad.to_string();
  const Status no_soi = mjpeg_to_rgb(garbage.data() + 2, garbage.size() - 2, 64, 48, &out);
  EXPECT_NE(no_soi.message().find("SOI"), std::string::npos) << no_soi.to_string();
  const Status size = mjpeg_to_rgb(jpeg.data(), jpeg.size(), 80, 48, &out);
  EXPECT_NE(size.message().find("64x48"), std::string::npos) << size.to_string();
}

TEST(V4l2Camera, ADeviceThatIsNotThereOrNotACameraIsNamedInTheError) {
  SteadyClock clock;
  Result<std::unique_ptr<V4l2Camera>> none = V4l2Camera::open("/dev/wood3d-no-such-video", clock);
  ASSERT_FALSE(none.is_ok());
  EXPECT_EQ(none.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(none.status().message().find("/dev/wood3d-no-such-video"), std::string::npos);
  Result<std::unique_ptr<V4l2Camera>> null = V4l2Camera::open("/dev/null", clock);
  ASSERT_FALSE(null.is_ok());
  EXPECT_NE(null.status().message().find("/dev/null"), std::string::npos) << null.status().message();
  EXPECT_NE(null.status().message().find("VIDIOC_QUERYCAP"), std::string::npos) << null.status().message();
}

TEST(V4l2Camera, OnARealDeviceItCapturesAtTheFixedSettings) {
  std::string device;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec))
    if (e.path().filename().string().rfind("video", 0) == 0) device = e.path().string();
  if (device.empty()) GTEST_SKIP() << "no /dev/video* on this machine: needs a V4L2 device (vivid in the QEMU guest)";
  SteadyClock clock;
  Result<std::unique_ptr<V4l2Camera>> cam = V4l2Camera::open(device, clock);
  ASSERT_TRUE(cam.is_ok()) << cam.status().to_string();
  CameraSettings s;
  s.width = 640;
  s.height = 480;
  s.exposure_us = 20000;
  ASSERT_TRUE((*cam)->configure(s).is_ok());
  ASSERT_TRUE((*cam)->start().is_ok());
  Result<Frame> f = (*cam)->capture(std::chrono::seconds(3));
  ASSERT_TRUE(f.is_ok()) << f.status().to_string();
  EXPECT_EQ(f->rgb.width, 640);
  EXPECT_EQ(f->rgb.channels, 3);
}

}  // namespace
}  // namespace wood3d::hal::v4l2
