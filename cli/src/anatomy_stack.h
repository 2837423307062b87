// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The stack-level parts of `wood3d anatomy` (anatomy_command.cpp): the binned
// voxel volume its 3D measures run on, the lumens followed through the stack
// (lumens.csv), and the 3D summary in anatomy.json.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>

#include "wood3d/anatomy/volume_measures.h"
#include "wood3d/pipeline/lumens.h"

namespace wood3d::cli {

// A cell of sections.csv and lumens.csv: the number (format_number), empty
// when it is not finite.
std::string csv_field(double v);

// Sections binned b x b into the slices of a voxel volume
// (anatomy::append_binned_section).
class VolumeBuilder {
 public:
  VolumeBuilder(int bin, double pixel_um, double z_um);
  // `wall` CV_8UC1 nonzero = wall; `coverage` empty (all covered) or CV_8UC1.
  void add(const cv::Mat& wall, const cv::Mat& coverage);
  const anatomy::VoxelVolume& volume() const { return volume_; }
  int bin() const { return bin_; }

 private:
  int bin_;
  anatomy::VoxelVolume volume_;
};

// One lumen along the stack, for lumens.png.
struct LumenProfile {
  double area_mean_um2 = 0;
  std::vector<double> depth_um;  // section index x section spacing
  std::vector<double> area_um2;
  std::vector<double> drift_um;  // distance of its centroid from where it was in its first section
};

// What the rows of lumens.csv add up to: anatomy.json's `lumens` and lumens.png.
struct LumenStats {
  int sections = 0;
  double z_um = 0;
  int tracked = 0, start_inside = 0, end_inside = 0, through = 0, cut = 0;
  // Of the lumens not cut by the border; tortuosity and taper of those seen in two sections or more.
  std::vector<double> sections_seen, tortuosity, taper_um_per_mm;
  // Up to `profiles` uncut lumens seen in the most sections (see LumenPaths::stats), by mean area.
  std::vector<LumenProfile> longest;
};

// Lumens followed from section to section by their tracked id
// (pipeline::LumenTracker), inside the coverage.
class LumenPaths {
 public:
  explicit LumenPaths(double pixel_um, double z_um) : pixel_um_(pixel_um), z_um_(z_um) {}
  void add(int section, const cv::Mat& wall, const cv::Mat& coverage);
  std::string csv(int sections) const;
  LumenStats stats(int sections, std::size_t profiles) const;

 private:
  struct Seen {
    int z;
    double area_px, cx, cy;
    bool cut;
  };
  pipeline::LumenTracker tracker_;
  std::map<int, std::vector<Seen>> lumens_;
  double pixel_um_, z_um_;
};

nlohmann::ordered_json lumens_json(const LumenStats& s);
nlohmann::ordered_json volume_json(const anatomy::VolumeMeasures& m, const anatomy::VoxelVolume& v, int bin);

}  // namespace wood3d::cli
