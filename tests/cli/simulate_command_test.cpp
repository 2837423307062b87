// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/simulate_command.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "wood3d/base/file_util.h"
#include "../support/temp_dir.h"

namespace wood3d::cli {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) { return test_support::scratch_path("sim", name); }

SimulateOptions small(const fs::path& out, std::uint64_t seed = 3) {
  SimulateOptions o;
  o.species = sim::Species::kWalnut;
  o.sections = 4;
  o.seed = seed;
  o.output = out;
  o.width = 320;
  o.height = 256;
  return o;
}

TEST(Simulate, WritesSectionsTruthAndAManifestThatAgree) {
  const fs::path out = scratch("layout");
  SimulateOptions o = small(out);
  o.disturbances.torn_rate = 1.0;  // every section has a defect mask
  ASSERT_TRUE(run_simulate(o).is_ok());
  const auto manifest = nlohmann::json::parse(*read_file(out / "manifest.json"));
  ASSERT_EQ(manifest["sections"].size(), 4u);
  EXPECT_EQ(manifest["specimen"]["species"], "walnut");
  EXPECT_EQ(manifest["camera"]["settings"]["exposure_us"], 248640);
  EXPECT_EQ(manifest["pedal"]["presses_detected"], 4);
  EXPECT_EQ(manifest["pedal"]["microtome_pulses"], 4);
  for (int k = 0; k < 4; ++k) {
    const auto& s = manifest["sections"][static_cast<std::size_t>(k)];
    EXPECT_TRUE(fs::exists(out / s["file"].get<std::string>()));
    EXPECT_TRUE(fs::exists(out / s["labels"].get<std::string>()));
    ASSERT_FALSE(s["defect_mask"].is_null());
    EXPECT_TRUE(fs::exists(out / s["defect_mask"].get<std::string>()));
    EXPECT_EQ(s["conditions"]["slide"], k);
    EXPECT_GE(s["step_complete_ns"].get<std::int64_t>() - s["step_pulse_ns"].get<std::int64_t>(), 400000000);
  }
  // Section 0 is the reference: its image_to_reference is the identity.
  const auto& m0 = manifest["sections"][0]["image_to_reference"];
  EXPECT_NEAR(m0[0][0].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(m0[0][2].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(m0[1][1].get<double>(), 1.0, 1e-12);
  fs::remove_all(out);
}

TEST(Simulate, InvalidArgumentsFailWithoutCreatingAnything) {
  const fs::path out = scratch("bad");
  SimulateOptions o = small(out);
  o.sections = 0;
  const Status s = run_simulate(o);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("--sections = 0"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::is_empty(out.parent_path()) || !fs::exists(out.parent_path() / ("." + out.filename().string())));

  sim::Disturbances d;
  const Status unknown = disable_disturbances("noise,sparkle", &d);
  EXPECT_EQ(unknown.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(unknown.message().find("'sparkle'"), std::string::npos);
  EXPECT_FALSE(d.noise) << "names before the bad one still apply to the copy the caller discards";
}

TEST(Simulate, AnExistingOutputIsKeptUnlessForced) {
  const fs::path out = scratch("exists");
  fs::create_directories(out);
  ASSERT_TRUE(write_file_atomically(out / "keep.txt", std::string("mine")).is_ok());
  const Status s = run_simulate(small(out));
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(*read_file(out / "keep.txt"), "mine");
  SimulateOptions forced = small(out);
  forced.force = true;
  ASSERT_TRUE(run_simulate(forced).is_ok());
  EXPECT_FALSE(fs::exists(out / "keep.txt"));
  EXPECT_TRUE(fs::exists(out / "manifest.json"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace wood3d::cli
