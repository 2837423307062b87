// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The PNG plots of `wood3d anatomy`: per-section series along the stack in
// one image of panels, and the 3D local thickness histogram.

#include <filesystem>
#include <string>
#include <vector>

#include "wood3d/anatomy/volume_measures.h"
#include "wood3d/base/status.h"

namespace wood3d::cli {

struct PlotSeries {
  std::string title;           // with its unit
  std::vector<double> values;  // by section; NaN: no value (a gap)
};

// `path`: panels of 2 columns, each a series against the section index.
Status write_series_plot(const std::filesystem::path& path, const std::vector<PlotSeries>& series);
// `path`: the histogram's counts against thickness (µm).
Status write_histogram_plot(const std::filesystem::path& path, const std::string& title, const anatomy::Histogram& h);

}  // namespace wood3d::cli
