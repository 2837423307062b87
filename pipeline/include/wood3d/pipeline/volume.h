// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The growing 3-D label volume: one 8-bit slice per section (0 lumen or
// void, 1 cell wall), with its voxel spacing in µm so that everything
// downstream is in metric units. Slices are appended as sections arrive; the
// volume is the only state that grows with the stack.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/base/status.h"

namespace wood3d::pipeline {

struct Spacing {
  double x_um = 0.47;
  double y_um = 0.47;
  double z_um = 15.0;
};

// A region of interest in reference-frame pixels (before binning).
struct Roi {
  int x = 0, y = 0, width = 0, height = 0;  // width 0: the whole reference image
  bool whole() const { return width <= 0 || height <= 0; }
};

class Volume {
 public:
  // Slices must be width x height (after ROI and binning); spacing already
  // includes the binning.
  Volume(int width, int height, Spacing spacing);

  // Appends one slice: a CV_8UC1 mask, 255 (or any non-zero) = wall.
  Status append(const cv::Mat& mask);
  // Appends a copy of the last slice (a section cut but never imaged: the
  // slices after it keep their z). Fails on an empty volume.
  Status repeat_last();

  int width() const { return width_; }
  int height() const { return height_; }
  int depth() const { return depth_; }
  const Spacing& spacing() const { return spacing_; }
  std::size_t bytes() const { return slice_bytes() * slices_.size(); }
  std::size_t slice_bytes() const { return static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_); }
  // Label of voxel (x, y, z): 0 or 1.
  std::uint8_t at(int x, int y, int z) const {
    return slices_[static_cast<std::size_t>(z)][static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
                                                static_cast<std::size_t>(x)];
  }
  // Slice z, x fastest then y.
  const std::vector<std::uint8_t>& slice(int z) const { return slices_[static_cast<std::size_t>(z)]; }
  // All voxels, x fastest, then y, then z (a copy: for tests and small volumes).
  std::vector<std::uint8_t> labels() const;

 private:
  int width_, height_, depth_ = 0;
  Spacing spacing_;
  // One buffer per slice, so that appending never moves what is there: a
  // contiguous volume would copy itself at every doubling (100 ms at 32
  // full-size sections) in the middle of a session.
  std::vector<std::vector<std::uint8_t>> slices_;
};

// Key/value lines written into the NRRD header as comments (provenance).
struct NrrdProvenance {
  std::vector<std::pair<std::string, std::string>> fields;
};

// Writes a raw-encoded NRRD 0004 (readable by 3D Slicer, ParaView, ITK):
// type uint8, dimension 3, sizes x y z, spacings in µm ("space units"), durably.
Status write_nrrd(const std::filesystem::path& path, const Volume& volume, const NrrdProvenance& provenance = {});
struct NrrdReadOptions {
  // The volume (a byte per voxel) may need no more; refused (kUnavailable)
  // from the header's sizes, before anything is allocated.
  std::uint64_t max_bytes = UINT64_MAX;
  // The stored values that are wall (1); empty: every nonzero value.
  std::vector<long long> wall_values;
};

// What the file held, for the caller's warnings and provenance.
struct NrrdInfo {
  std::string type, encoding;  // as the header names them
  bool detached = false;       // the data was in a separate file (.nhdr)
  std::vector<long long> values;      // the distinct stored values, ascending (the first 16)
  std::uint64_t distinct_values = 0;  // how many there are
};

// Reads a 3-D label volume: what write_nrrd writes and what 3D Slicer, teem
// and ITK write (raw, gzip or bzip2 data, attached or in a detached .nhdr's
// data file; uint8, int8, uint16 or int16 of either endianness; spacing from
// `space directions` or `spacings`, in any length unit). Errors name the file
// and the field.
Result<Volume> read_nrrd(const std::filesystem::path& path, const NrrdReadOptions& options = {}, NrrdInfo* info = nullptr);

}  // namespace wood3d::pipeline
