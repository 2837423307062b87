// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// What varies along the radial axis: the choice of that axis when it is not
// given, and the earlywood/latewood boundaries of a conifer section.

#include <vector>

#include "wood3d/anatomy/section_measures.h"

namespace wood3d::anatomy {

struct AxisChoice {
  RadialAxis axis = RadialAxis::kX;
  double evidence = 1;  // variance of the banded mean lumen area, chosen axis / other axis
};

// Tracheids/fibres (not vessels) binned into bands `band_px` wide along x
// and along y: the axis whose bands differ more in mean lumen area is
// radial (a growth ring grades lumens radially, tangentially they repeat).
// x when neither stands out by a factor of 1.2.
AxisChoice choose_radial_axis(const std::vector<LumenMeasures>& lumens, double band_px);

// Fibres with a Mork's index binned by `radial_px` into bins `bin_px` wide,
// the latewood fraction (mork >= 1) smoothed over three bins; the places
// where it crosses 1/2, interpolated between bin centres. Two crossings
// closer than three bins are a flicker and dropped.
std::vector<WoodBoundary> find_boundaries(const std::vector<LumenMeasures>& lumens, double bin_px, int extent_px);

}  // namespace wood3d::anatomy
