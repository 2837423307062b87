// SPDX-License-Identifier: AGPL-3.0-or-later
// The PNG encoder (base/png.h) against an independent decoder (libpng, through
// OpenCV), and its checksum against the standard check value.

#include "wood3d/base/png.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../support/test_images.h"

namespace wood3d {
namespace {

using test_support::noisy_image;

cv::Mat decode(const std::vector<std::uint8_t>& bytes) {
  return cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<std::uint8_t*>(bytes.data())),
                      cv::IMREAD_UNCHANGED);
}

TEST(PngEncoder, LibpngDecodesExactlyWhatWasEncodedInEveryMode) {
  for (const PngCompression mode : {PngCompression::kFast, PngCompression::kStored, PngCompression::kRuns}) {
    for (const int channels : {1, 3}) {
      const ImageU8 img = noisy_image(317, 211, channels, 3);
      Result<std::vector<std::uint8_t>> png = encode_png_fast(img, mode);
      ASSERT_TRUE(png.is_ok()) << png.status().to_string();
      const cv::Mat m = decode(*png);
      ASSERT_EQ(m.cols, 317);
      ASSERT_EQ(m.rows, 211);
      ASSERT_EQ(m.channels(), channels);
      int differing = 0;
      for (int y = 0; y < m.rows; ++y)
        for (int x = 0; x < m.cols; ++x)
          for (int ch = 0; ch < channels; ++ch) {
            // OpenCV decodes colour as B G R; we store R G B.
            const int cv_ch = channels == 3 ? 2 - ch : 0;
            const std::uint8_t v = channels == 3 ? m.at<cv::Vec3b>(y, x)[cv_ch] : m.at<std::uint8_t>(y, x);
            differing += v != img.row(y)[x * channels + ch];
          }
      EXPECT_EQ(differing, 0);
      if (mode == PngCompression::kFast) {
        EXPECT_LT(png->size(), img.pixels.size()) << "Huffman coding saves something";
      }
    }
  }
}

// A section's coverage at the station's size: 255 inside a slightly turned
// and shifted rectangle, 0 around it. Huffman coding alone stops at one bit
// a byte; kRuns finds the runs, and libpng reads it back exactly.
TEST(PngEncoder, RunsTakeACoverageToAFewKilobytes) {
  ImageU8 img(1280, 1024, 1, 0);
  cv::Mat m(1024, 1280, CV_8U, img.pixels.data());
  const std::vector<cv::Point> corners = {{23, 9}, {1279, 31}, {1262, 1023}, {0, 1004}};
  cv::fillConvexPoly(m, corners, cv::Scalar(255));
  Result<std::vector<std::uint8_t>> fast = encode_png_fast(img, PngCompression::kFast);
  Result<std::vector<std::uint8_t>> runs = encode_png_fast(img, PngCompression::kRuns);
  ASSERT_TRUE(fast.is_ok() && runs.is_ok());
  EXPECT_GT(fast->size(), 1280u * 1024 / 8) << "Huffman-only: at least one bit a pixel";
  EXPECT_LT(runs->size(), 8u * 1024);
  const cv::Mat back = decode(*runs);
  ASSERT_EQ(back.size(), m.size());
  EXPECT_EQ(cv::countNonZero(back != m), 0);
  std::printf("coverage 1280x1024: %zu bytes fast, %zu bytes runs\n", fast->size(), runs->size());
}

TEST(PngEncoder, RefusesAnEmptyImageNamingIt) {
  ImageU8 empty;
  Result<std::vector<std::uint8_t>> png = encode_png_fast(empty, PngCompression::kFast);
  ASSERT_FALSE(png.is_ok());
  EXPECT_NE(png.status().message().find("0x0"), std::string::npos);
}

TEST(Crc32, GivesTheStandardCheckValue) {
  const std::string text = "123456789";  // the CRC-32 catalogue's check input
  EXPECT_EQ(crc32_of(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()), 0xCBF43926u);
  EXPECT_EQ(crc32_of(nullptr, 0), 0u);
}

}  // namespace
}  // namespace wood3d
