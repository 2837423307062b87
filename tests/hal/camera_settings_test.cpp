// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/hal/camera_settings.h"

#include <gtest/gtest.h>

namespace wood3d::hal {
namespace {

TEST(CameraSettings, DefaultsAreThePapersTableOne) {
  const CameraSettings s;
  EXPECT_EQ(s.exposure_us, 248640);
  EXPECT_DOUBLE_EQ(s.brightness_percent, 90.0);
  EXPECT_DOUBLE_EQ(s.analogue_gain, 1.0);
  EXPECT_DOUBLE_EQ(s.saturation, 1.5);
  EXPECT_DOUBLE_EQ(s.black_level_percent, 0.0);
  EXPECT_DOUBLE_EQ(s.gamma, 0.6);
  EXPECT_DOUBLE_EQ(s.white_level_percent, 100.0);
  EXPECT_FALSE(s.auto_exposure);
  EXPECT_FALSE(s.auto_white_balance);
  EXPECT_EQ(s.width, 1280);
  EXPECT_EQ(s.height, 1024);
  EXPECT_TRUE(validate(s).is_ok());
}

TEST(CameraSettings, ValidationNamesTheFieldAndValue) {
  CameraSettings s;
  s.exposure_us = -5;
  Status st = validate(s);
  EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(st.message().find("exposure_us = -5"), std::string::npos) << st.message();

  s = CameraSettings{};
  s.white_level_percent = 10;
  s.black_level_percent = 20;
  st = validate(s);
  EXPECT_NE(st.message().find("white_level_percent"), std::string::npos) << st.message();

  s = CameraSettings{};
  s.gamma = 0.0;
  EXPECT_NE(validate(s).message().find("gamma = 0"), std::string::npos);
}

TEST(CameraSettings, DifferingSettingsListsExactlyTheChangedFields) {
  const CameraSettings a;
  CameraSettings b = a;
  EXPECT_TRUE(differing_settings(a, b).empty());
  b.exposure_us = 248600;
  b.colour_gains.blue = 1.2;
  const SettingSet d = differing_settings(a, b);
  const std::vector<Setting> v = d.to_vector();
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0], Setting::kExposure);
  EXPECT_EQ(v[1], Setting::kColourGains);
}

}  // namespace
}  // namespace wood3d::hal
