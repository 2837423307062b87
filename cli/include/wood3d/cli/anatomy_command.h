// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// `wood3d anatomy`: the per-section measures of quantitative wood anatomy
// (anatomy/section_measures.h) on every section of
//   - a `wood3d process` output directory: its masks/NNNN.png (255 wall, in
//     the reference frame, full resolution) with the pixel size from its
//     report.json (config.pixel_spacing_um), or a daemon session's
//     pipeline/ (the pixel size, the section spacing and the cuts not
//     imaged from its volume.nrrd's header), or
//   - a label NRRD (volume.nrrd or any other: nonzero = wall), its in-plane
//     spacing as the pixel size,
// into
//   OUT/anatomy.json   the summary over the sections, with units and options
//   OUT/sections.csv   one row per section (columns in docs/anatomy.md)
//   OUT/lumens.csv     one row per lumen followed through the stack
// and the 3D measures (anatomy/volume_measures.h) of the stack binned
// `bin` x `bin` in anatomy.json's "volume".
// Everything is read and measured before OUT is created; it appears complete
// or not at all, and an existing OUT is only replaced with `force`.

#include <filesystem>
#include <string>

#include "wood3d/base/status.h"

namespace wood3d::cli {

struct AnatomyOptions {
  std::filesystem::path input;   // a process output directory or a .nrrd/.nhdr file
  std::filesystem::path output;
  std::string roi;               // "x,y,w,h" in section pixels; empty: the whole section
  std::string radial_axis = "auto";  // x | y | auto (decided once, on the middle section)
  double vessel_min_diameter_um = 45.0;
  int bin = 2;                   // the 3D measures on bin x bin pixels per voxel
  bool force = false;
};

struct AnatomySummary {
  int sections = 0;             // rows of sections.csv
  int sections_not_imaged = 0;  // of them, cut but not imaged
  std::string radial_axis;  // the one used
  double porosity_mean = 0;
  double cell_density_mean_per_mm2 = 0;
  double ms_per_section = 0;
  double porosity_3d = 0;
  double box_dimension_3d = 0;
  int lumens_tracked = 0;
};

Status run_anatomy(const AnatomyOptions& options, AnatomySummary* summary = nullptr);

}  // namespace wood3d::cli
