// SPDX-License-Identifier: AGPL-3.0-or-later
// The simulated camera through the hal::Camera interface: it honours the
// settings, reports them, takes its exposure time, and images the stage.

#include "wood3d/sim/sim_camera.h"

#include <gtest/gtest.h>

#include "wood3d/sim/sim_station.h"
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::sim {
namespace {

using std::chrono::milliseconds;

double mean_of(const ImageU8& img, int channel) {
  double s = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) s += img.at(x, y, channel);
  return s / (static_cast<double>(img.width) * img.height);
}

struct Bench {
  VirtualClock clock;
  SimStation station;
  explicit Bench(std::uint64_t seed = 1, Disturbances d = Disturbances::none())
      : station(make_config(seed, d), clock) {}
  static SimStationConfig make_config(std::uint64_t seed, Disturbances d) {
    SimStationConfig c;
    c.seed = seed;
    c.width = 320;
    c.height = 256;
    c.disturbances = d;
    return c;
  }
  hal::CameraSettings small() const {
    hal::CameraSettings s;
    s.width = 320;
    s.height = 256;
    return s;
  }
  void cut_one() {
    ASSERT_TRUE(station.microtome().pulse(milliseconds(20)).is_ok());
    clock.sleep_for(milliseconds(600));
  }
};

TEST(SimCamera, ReportsTheAppliedSettingsAndTakesTheExposureTime) {
  Bench b;
  SimCamera& cam = b.station.camera();
  ASSERT_TRUE(cam.configure(b.small()).is_ok());
  ASSERT_TRUE(cam.start().is_ok());
  const hal::Nanos t0 = b.clock.now();
  Result<hal::Frame> f = cam.capture(milliseconds(1000));
  ASSERT_TRUE(f.is_ok()) << f.status().to_string();
  EXPECT_EQ(f->metadata.applied, b.small());
  EXPECT_TRUE(f->metadata.not_applied_by_device.empty());
  EXPECT_EQ(f->metadata.timestamp, t0);
  EXPECT_EQ(b.clock.now() - t0, milliseconds(248) + std::chrono::microseconds(640) + milliseconds(40));
  EXPECT_EQ(f->rgb.width, 320);
  EXPECT_FALSE(cam.last_truth()->tissue) << "nothing cut yet: an empty slide";
}

TEST(SimCamera, ImagesTheSectionTheStageHolds) {
  Bench b;
  SimCamera& cam = b.station.camera();
  ASSERT_TRUE(cam.configure(b.small()).is_ok());
  ASSERT_TRUE(cam.start().is_ok());
  for (int k = 0; k < 3; ++k) {
    b.cut_one();
    ASSERT_TRUE(cam.capture(milliseconds(1000)).is_ok());
    ASSERT_TRUE(cam.last_truth()->tissue);
    EXPECT_EQ(cam.last_truth()->conditions.slide, k);
    EXPECT_EQ(cam.last_truth()->sequence, static_cast<std::uint64_t>(k));
  }
}

TEST(SimCamera, ExposureGainAndGammaChangeTheImageAsASensorWould) {
  Bench b;
  SimCamera& cam = b.station.camera();
  b.cut_one();
  auto capture_with = [&](hal::CameraSettings s) {
    EXPECT_TRUE(cam.configure(s).is_ok());
    EXPECT_TRUE(cam.start().is_ok());
    Result<hal::Frame> f = cam.capture(milliseconds(2000));
    EXPECT_TRUE(f.is_ok());
    return mean_of(f->rgb, 1);
  };
  hal::CameraSettings s = b.small();
  const double base = capture_with(s);
  s.exposure_us /= 2;
  const double half = capture_with(s);
  s = b.small();
  s.analogue_gain = 0.5 * 2 + 0.5;  // 1.5
  const double gained = capture_with(s);
  s = b.small();
  s.gamma = 1.0;
  const double linear = capture_with(s);
  EXPECT_LT(half, 0.85 * base);
  EXPECT_GT(half, 0.5 * base);  // gamma 0.6 compresses the halving
  EXPECT_GT(gained, 1.1 * base);
  EXPECT_LT(linear, base);      // gamma < 1 brightens
}

TEST(SimCamera, ATimeoutShorterThanTheExposureTimesOut) {
  Bench b;
  SimCamera& cam = b.station.camera();
  ASSERT_TRUE(cam.configure(b.small()).is_ok());
  ASSERT_TRUE(cam.start().is_ok());
  const hal::Nanos t0 = b.clock.now();
  Result<hal::Frame> f = cam.capture(milliseconds(100));
  ASSERT_FALSE(f.is_ok());
  EXPECT_EQ(f.status().code(), ErrorCode::kTimeout);
  EXPECT_EQ(b.clock.now() - t0, milliseconds(100));
}

TEST(SimCamera, RefusesAutoExposure) {
  Bench b;
  hal::CameraSettings s = b.small();
  s.auto_exposure = true;
  EXPECT_EQ(b.station.camera().configure(s).code(), ErrorCode::kInvalidArgument);
}

TEST(SimCamera, SameSeedSameFramesDifferentSeedDifferentFrames) {
  auto first_frame = [](std::uint64_t seed) {
    Bench b(seed, Disturbances{});
    EXPECT_TRUE(b.station.camera().configure(b.small()).is_ok());
    EXPECT_TRUE(b.station.camera().start().is_ok());
    b.cut_one();
    return b.station.camera().capture(milliseconds(1000))->rgb;
  };
  EXPECT_EQ(first_frame(3), first_frame(3));
  EXPECT_NE(first_frame(3), first_frame(4));
}

}  // namespace
}  // namespace wood3d::sim
