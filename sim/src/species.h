// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The factories behind make_specimen(), one file per species.

#include <cstdint>
#include <memory>

#include "wood3d/sim/specimen.h"

namespace wood3d::sim {

std::unique_ptr<Specimen> make_spruce(std::uint64_t seed);
std::unique_ptr<Specimen> make_walnut(std::uint64_t seed);

}  // namespace wood3d::sim
