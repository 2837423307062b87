// SPDX-License-Identifier: AGPL-3.0-or-later
// The libcamera backend where no camera is needed (none here: the QEMU
// guest with vimc runs the rest, through the conformance suite).
#include "wood3d/hal/libcamera/libcamera_camera.h"

#include <gtest/gtest.h>

namespace wood3d::hal::libcamera_backend {
namespace {

TEST(Libcamera, WithoutACameraOpenSaysSoAndAnUnknownIdIsNamed) {
  SteadyClock clock;
  Result<std::unique_ptr<LibcameraCamera>> first = LibcameraCamera::open("", clock);
  if (first.is_ok()) GTEST_SKIP() << "this machine has a camera: " << (*first)->name();
  EXPECT_EQ(first.status().code(), ErrorCode::kNotFound) << first.status().to_string();
  EXPECT_NE(first.status().message().find("no camera"), std::string::npos);
  Result<std::unique_ptr<LibcameraCamera>> named = LibcameraCamera::open("/base/wood3d/no-such-camera", clock);
  ASSERT_FALSE(named.is_ok());
  EXPECT_EQ(named.status().code(), ErrorCode::kNotFound);
}

}  // namespace
}  // namespace wood3d::hal::libcamera_backend
