// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Images for the tests of what stores and encodes them.

#include <cstdint>
#include <random>

#include "wood3d/base/image.h"

namespace wood3d::test_support {

// A smooth ramp plus noise: like a section, neither constant nor random.
inline ImageU8 noisy_image(int w, int h, int c, unsigned seed) {
  ImageU8 img;
  img.reset(w, h, c, 0);
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w * c; ++x)
      img.row(y)[x] = static_cast<std::uint8_t>((x / c + 2 * y) % 200 + static_cast<int>(rng() % 40));
  return img;
}

}  // namespace wood3d::test_support
