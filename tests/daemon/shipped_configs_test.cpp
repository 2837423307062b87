// SPDX-License-Identifier: AGPL-3.0-or-later
// The configurations the package ships load with the daemon's own loader and
// say what their comments say: sim.toml, the bench configs (libcamera on a
// Pi's header, V4L2 with a CP2112 adapter) and the packaged default
// /etc/wood3d/wood3dd.toml (sim.toml, idle).
#include <gtest/gtest.h>

#include <filesystem>

#include "config_check.h"
#include "daemon_config.h"

namespace wood3d::daemon {
namespace {

namespace fs = std::filesystem;
const fs::path kConfigDir = WOOD3D_SOURCE_CONFIG_DIR;
const fs::path kDefaultConfig = WOOD3D_PACKAGED_DEFAULT_CONFIG;

DaemonConfig load(const fs::path& p) {
  Result<DaemonConfig> c = load_daemon_config(p);
  EXPECT_TRUE(c.is_ok()) << c.status().to_string();
  return c.is_ok() ? *c : DaemonConfig{};
}

TEST(ShippedConfigs, BenchLibcameraIsThePiHeaderWithTheLibcameraCamera) {
  const DaemonConfig c = load(kConfigDir / "bench-libcamera.toml");
  EXPECT_EQ(c.camera_backend, "libcamera");
  EXPECT_EQ(c.camera_device, "");
  EXPECT_EQ(c.gpio_backend, "libgpiod");
  EXPECT_EQ(c.gpio_chip, "gpiochip0");
  EXPECT_EQ(c.pedal_line, 17);  // BCM 17, header pin 11
  EXPECT_EQ(c.microtome_line, 27);
  EXPECT_EQ(c.step_complete_line, 22);
  EXPECT_EQ(c.pedal_bias, "pull-up");
  EXPECT_TRUE(c.pedal.active_low);
  EXPECT_FALSE(c.virtual_clock);
  EXPECT_FALSE(c.script.open_at_launch);
  EXPECT_EQ(c.camera.exposure_us, 248640);
  EXPECT_EQ(c.data_dir, fs::path("/var/lib/wood3d"));
}

TEST(ShippedConfigs, BenchUvcIsV4l2WithTheCp2112Adapter) {
  const DaemonConfig c = load(kConfigDir / "bench-uvc.toml");
  EXPECT_EQ(c.camera_backend, "v4l2");
  EXPECT_EQ(c.camera_device, "/dev/video0");
  EXPECT_EQ(c.gpio_backend, "libgpiod");
  EXPECT_EQ(c.gpio_chip, "cp2112");
  EXPECT_EQ(c.pedal_line, 0);
  EXPECT_EQ(c.microtome_line, 1);
  EXPECT_EQ(c.step_complete_line, 2);
  EXPECT_EQ(c.pedal_bias, "as-is");
  EXPECT_FALSE(c.virtual_clock);
  EXPECT_FALSE(c.script.open_at_launch);
  EXPECT_EQ(c.session.cycle.capture_timeout, std::chrono::milliseconds(3000));
}

TEST(ShippedConfigs, ThePackagedDefaultIsTheSimulatedStationIdle) {
  const DaemonConfig sim = load(kConfigDir / "sim.toml");
  const DaemonConfig def = load(kDefaultConfig);
  EXPECT_TRUE(sim.script.open_at_launch);
  EXPECT_FALSE(def.script.open_at_launch);
  EXPECT_EQ(def.camera_backend, "sim");
  EXPECT_EQ(def.gpio_backend, "sim");
  EXPECT_EQ(def.script.presses, sim.script.presses);
  EXPECT_EQ(def.data_dir, fs::path("/var/lib/wood3d"));
}

TEST(ShippedConfigs, CheckConfigOpensTheSimulatedStationAndReportsNothingUnapplied) {
  char* text = nullptr;
  std::size_t size = 0;
  std::FILE* out = open_memstream(&text, &size);
  ASSERT_NE(out, nullptr);
  const Status st = check_config(kConfigDir / "sim.toml", out);
  std::fclose(out);
  const std::string report(text, size);
  std::free(text);
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  EXPECT_NE(report.find("one frame 1280x1024"), std::string::npos) << report;
  EXPECT_NE(report.find("0 of 11 settings cannot be applied"), std::string::npos) << report;
}

TEST(ShippedConfigs, CheckConfigNamesTheFileKeyAndDeviceThatIsMissing) {
  const fs::path dir = fs::temp_directory_path() / ("wood3d-check-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / "bench.toml";
  {
    std::FILE* f = std::fopen(p.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("[camera]\nbackend = \"v4l2\"\ndevice = \"/dev/video-wood3d-absent\"\n[sim]\nclock = \"real\"\n", f);
    std::fclose(f);
  }
  std::FILE* out = std::fopen("/dev/null", "w");
  const Status st = check_config(p, out);
  std::fclose(out);
  fs::remove_all(dir);
  EXPECT_EQ(st.code(), ErrorCode::kNotFound);
  EXPECT_NE(st.message().find("bench.toml: camera.device = \"/dev/video-wood3d-absent\""), std::string::npos) << st.to_string();
}

}  // namespace
}  // namespace wood3d::daemon
