// SPDX-License-Identifier: AGPL-3.0-or-later
// The simulator's pixels are the same on every architecture: the CRC-32s of
// fully disturbed sections (motion, distortion, illumination, stain, white
// balance, vignetting, defocus, defects, noise), measured on amd64, must come
// out of the arm64 build too (run under qemu-user by scripts/cross-arm64.sh;
// docs/arm64.md). A deliberate change of the renderer changes them: then
// update the constants below from the failure message, on amd64.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>

#include "../support/render_helpers.h"
#include "wood3d/base/png.h"
#include "wood3d/sim/section_plan.h"

namespace wood3d::sim {
namespace {

struct Golden {
  Species species;
  int slide;
  std::uint32_t rgb_crc, labels_crc;
};

std::uint32_t crc(const ImageU8& image) { return crc32_of(image.pixels.data(), image.pixels.size()); }

TEST(PixelExact, DisturbedSectionsHaveTheSamePixelsOnEveryArchitecture) {
  const Golden golden[] = {
      {Species::kSpruce, 3, 0x2f1ea21fu, 0xb7fed8f8u},
      {Species::kWalnut, 5, 0xb65655a6u, 0x52846d3du},
      {Species::kHoneycomb, 2, 0x934187d0u, 0x2e703c40u},
  };
  for (const Golden& g : golden) {
    const auto specimen = make_specimen(g.species, 11);
    SectionPlanner planner(12, Disturbances{}, 1280, 1024);
    const RenderedSection r = testing::render_plain(*specimen, planner.at(g.slide), true, 13);
    ASSERT_EQ(r.rgb.width, 1280);
    ASSERT_EQ(r.rgb.height, 1024);
    char got[64];
    std::snprintf(got, sizeof got, "0x%08xu, 0x%08xu", crc(r.rgb), crc(r.labels));
    EXPECT_EQ(crc(r.rgb), g.rgb_crc) << species_name(g.species) << " slide " << g.slide << ": {" << got << "}";
    EXPECT_EQ(crc(r.labels), g.labels_crc) << species_name(g.species) << " slide " << g.slide << ": {" << got << "}";
  }
}

}  // namespace
}  // namespace wood3d::sim
