// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Cells arranged in radial files, the way the cambium lays them down: a file
// is a band of constant tangential width (along y), divided radially (along
// x) into cells whose radial size and wall thickness follow the growth ring.
// Spruce tracheids and walnut fibres are both such lattices; rays are narrow
// files of long, thin-walled cells.
//
// Along z every lumen drifts within its cell on its own random sinusoid, and
// every file and cell boundary a little (zero mean, so the block as a whole
// does not move), and a few cells taper: their lumen shrinks to nothing and opens again, the
// overlapping tapered end of a tracheid.

#include <cstdint>
#include <memory>
#include <vector>

#include "wood3d/sim/random.h"
#include "wood3d/sim/specimen.h"

namespace wood3d::sim {

// A boundary line that drifts with z: position + amp * sin(2 pi z / wavelength + phase).
struct DriftingLine {
  double position = 0;
  double amplitude = 0;
  double wavenumber = 0;  // 2 pi / wavelength
  double phase = 0;
  double at(double z) const;
};

struct LatticeCell {
  std::size_t boundary = 0;  // index of its lower x boundary in the file's boundary list
  float wall = 2.5f;         // single wall thickness, µm
  float taper_z = 0;         // centre of a tapered end (if tapers)
  float taper_half_length = 0;  // 0: does not taper
  float roundness = 0.55f;   // lumen corner radius as a fraction of its smaller half-size
  float offset_x = 0, offset_y = 0;  // lumen off the box centre (uneven wall), µm
  // The lumen's own lateral drift along z: amplitude, wavenumber, phases.
  // Hundreds of cells drift independently in a field of view, so their mean
  // (what registration sees) stays near zero.
  float drift_amp = 0, drift_k = 0, drift_phase_x = 0, drift_phase_y = 0;
};

struct LatticeFile {
  std::size_t boundary = 0;  // index of its lower y boundary in the lattice's list
  bool ray = false;
  std::vector<DriftingLine> x_boundaries;  // cells.size() + 1, increasing
  std::vector<LatticeCell> cells;
};

struct FileLattice {
  std::vector<DriftingLine> y_boundaries;  // files.size() + 1, increasing
  std::vector<LatticeFile> files;
};

// What a cross-section of a lattice looks like at one z: boundaries resolved,
// with a coarse index (1 µm bins) to find a cell in O(1).
class LatticeSlice {
 public:
  LatticeSlice(const FileLattice& lattice, double z_um);
  float distance(double x, double y) const;
  void distance_row(double x0, double y0, double dx, double dy, int n, float* out) const;
  void distance_points(const double* xs, const double* ys, int n, float* out) const;

 private:
  struct Cell {
    float x0, x1;       // box
    float hx, hy;       // lumen half extents (<= 0: closed lumen)
    float cx, cy;       // lumen centre
    float radius;       // lumen corner radius
  };
  struct File {
    float y0, y1;
    std::vector<Cell> cells;
    std::vector<std::uint16_t> x_index;  // 1-µm bin -> first cell that may contain it
  };
  int find_file(double y) const;
  int find_cell(const File& f, double x) const;
  template <typename PointAt>
  void distance_along(PointAt point_at, int n, float* out) const;
  static float cell_distance(const Cell& c, float y0, float y1, double x, double y);

  double origin_ = -kSpecimenHalfExtentUm;
  std::vector<File> files_;
  std::vector<std::uint16_t> y_index_;
};

// A closed lumen or the outside of the lattice reports this distance (µm):
// solid everywhere near.
inline constexpr float kFarInsideWall = 50.0f;

}  // namespace wood3d::sim
