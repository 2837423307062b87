// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/base/status.h"

#include <gtest/gtest.h>

namespace wood3d {
namespace {

TEST(Status, DefaultIsOkAndCarriesNoMessage) {
  const Status s;
  EXPECT_TRUE(s.is_ok());
  EXPECT_EQ(s.code(), ErrorCode::kOk);
  EXPECT_EQ(s.to_string(), "ok");
}

TEST(Status, ErrorKeepsCodeAndMessageAndTakesContext) {
  const Status s = invalid_argument("exposure_us = -5").with_context("config.toml");
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(s.to_string(), "invalid_argument: config.toml: exposure_us = -5");
}

Status fails_then_returns(int* reached) {
  WOOD3D_RETURN_IF_ERROR(timeout_error("no frame"));
  *reached = 1;
  return Status::ok();
}

TEST(Status, ReturnIfErrorStopsAtTheFirstError) {
  int reached = 0;
  EXPECT_EQ(fails_then_returns(&reached).code(), ErrorCode::kTimeout);
  EXPECT_EQ(reached, 0);
}

TEST(Result, HoldsValueOrStatus) {
  Result<int> good = 42;
  ASSERT_TRUE(good.is_ok());
  EXPECT_EQ(*good, 42);
  Result<int> bad = not_found("sections/0007.png");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().code(), ErrorCode::kNotFound);
}

TEST(Result, OkStatusWithoutValueIsAnInternalError) {
  Result<int> r = Status::ok();
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kInternal);
}

}  // namespace
}  // namespace wood3d
