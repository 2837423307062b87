// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// The 3D measures of quantitative wood anatomy on a labelled voxel volume
// (docs/anatomy.md, "In 3D"): porosity; the wall surface per volume by the
// Cauchy-Crofton formula over the 13 directions of the voxel lattice (which
// does not count the staircase of a voxelised surface); the local wall
// thickness in 3D (largest inscribed sphere, from an exact Euclidean distance
// transform); the Euler characteristic of the wall (26-connected) and of the
// lumen space (6-connected); the degree of anisotropy from the mean intercept
// lengths; and the 3D box-counting dimension of the wall (box_counting.h).
//
// Voxels may be anisotropic (sections are thicker than pixels): every measure
// works in µm with the volume's spacing.
//
// Thread-safety: every function is a pure function of its arguments.

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "wood3d/anatomy/box_counting.h"
#include "wood3d/anatomy/section_measures.h"
#include "wood3d/base/status.h"

namespace wood3d::anatomy {

// Voxel labels. Void is outside the sample (around a registered section):
// neither wall nor lumen, left out of every measure.
inline constexpr std::uint8_t kLumenVoxel = 0;
inline constexpr std::uint8_t kWallVoxel = 1;
inline constexpr std::uint8_t kVoidVoxel = 2;

struct VoxelVolume {
  int width = 0, height = 0, depth = 0;
  double x_um = 0, y_um = 0, z_um = 0;  // voxel spacing
  std::vector<std::uint8_t> voxels;     // x fastest, then y, then z; kLumenVoxel / kWallVoxel / kVoidVoxel
  std::size_t slice_size() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }
  std::size_t size() const { return slice_size() * static_cast<std::size_t>(depth); }
};

// Appends a section binned `bin` x `bin` pixels per voxel as the next slice
// (the first one sets the volume's width and height; the caller sets the
// spacing): a voxel is void when at least half its pixels are outside the
// coverage, else wall when at least half of its covered pixels are wall,
// else lumen. `wall` CV_8UC1 nonzero = wall; `coverage` empty (all covered)
// or CV_8UC1 of the same size. kInvalidArgument when the binned size differs
// from the slices before.
Status append_binned_section(VoxelVolume& v, const cv::Mat& wall, const cv::Mat& coverage, int bin);

// kInvalidArgument naming the problem: no voxel, a size that does not match
// the buffer, a spacing that is not positive, a label other than 0/1/2.
Status check_volume(const VoxelVolume& v);

// The squared Euclidean distance (µm²) from every voxel centre to the nearest
// voxel centre with `feature` set (Felzenszwalb and Huttenlocher's separable
// lower envelope of parabolas, exact); ~1e30 where no feature is reachable.
std::vector<float> squared_distance_transform(const std::vector<std::uint8_t>& feature, int width, int height, int depth,
                                              const std::array<double, 3>& spacing_um);

// The local thickness in 3D (BoneJ's Thickness): at every wall voxel the
// diameter of the largest sphere inside the wall (its centre's distance d to
// the nearest lumen voxel centre) that contains it, as 2 d - s with s the
// smallest spacing (a straight wall of t voxels: t when t is odd, t - 1 when
// even, as local_thickness.h in 2D). Void does not end a sphere; a sphere
// that leaves the volume or holds a void voxel is not trusted (the wall
// beyond is unknown) and no voxel it contains is measured. Returns, per
// voxel, the thickness in units of 1/16 of the smallest spacing (`unit_um`),
// rounded; 0: not wall; kThicknessUnmeasured: wall not measured. (2 bytes a
// voxel: with the 4-byte distance map, 7 bytes a voxel at the peak.)
inline constexpr std::uint16_t kThicknessUnmeasured = 0xFFFF;
inline constexpr int kThicknessSteps = 16;  // per smallest spacing
std::vector<std::uint16_t> local_thickness_3d(const VoxelVolume& v, double* unit_um);

struct Histogram {
  double bin_um = 0;                  // bin k holds the thickness k bin_um (rounded to it)
  std::vector<std::uint64_t> counts;
};

// Mean intercept length (MIL) along the 13 lattice directions, an ellipsoid
// 1/MIL(u)^2 = u^T M u fitted to them by least squares; DA = 1 - MIL_min /
// MIL_max of the ellipsoid (0 isotropic, 1 intercepts unbounded along one
// direction), the main direction the one of the longest MIL.
struct Anisotropy {
  double degree = 0;
  std::array<double, 3> main_direction{0, 0, 1};  // unit, x y z; z >= 0
  std::array<double, 3> mil_um{0, 0, 0};          // along the ellipsoid's axes, longest first (inf: no intersection)
  std::array<double, 13> direction_mil_um{};      // measured, by lattice direction (crofton_directions())
};

// The 13 lattice directions (x y z voxel steps) and their Crofton weights for
// a spacing: the fraction of the sphere of directions nearest each one (in µm).
struct CroftonDirection {
  std::array<int, 3> step;
  double weight;
};
std::array<CroftonDirection, 13> crofton_directions(const std::array<double, 3>& spacing_um);

struct EulerCharacteristic {
  long long wall_26 = 0;   // the wall, 26-connected (closed voxel cubes: V - E + F - C)
  long long lumen_6 = 0;   // the lumen space, 6-connected (the voxels' dual complex)
};
EulerCharacteristic euler_characteristic(const VoxelVolume& v);

// The wall's contribution to the Euler characteristic of the wood the
// sample was cut from (Odgaard and Gundersen 1993; BoneJ's Δχ): every cell
// of the wall's closed-cube complex (vertex, edge, face, cube) counted with
// the fraction of the 8, 4, 2 or 1 voxels around it that belong to the
// sample (wall or lumen, inside the volume). Space cut into samples shares
// each cell among them by these fractions, so the contributions add up to
// the whole's characteristic; on a box it is BoneJ's correction (a cell on
// a face counts 1/2, on an edge 1/4, at a corner 1/8), and the same rule
// holds along the void around a registered section. It assumes the wall
// meets the sample's border as it goes on beyond it. Connectivity (BoneJ's
// Conn) is 1 - Δχ.
double euler_contribution(const VoxelVolume& v);

struct VolumeOptions {
  bool thickness = true;  // the local thickness (the slowest measure)
  BoxCountOptions box_counting;
};

struct VolumeMeasures {
  std::uint64_t wall_voxels = 0, lumen_voxels = 0, void_voxels = 0;
  double sample_mm3 = 0;  // wall + lumen volume
  double porosity = 0;    // lumen / (wall + lumen)
  double surface_mm2 = 0;             // wall-lumen interface (Crofton, 13 directions)
  double surface_per_volume_per_mm = 0;  // surface / sample volume (BS/TV)
  double surface_per_wall_per_mm = 0;    // surface / wall volume (BS/BV)
  Distribution thickness_um;          // over wall voxels (NaN when not measured)
  Histogram thickness_histogram;
  EulerCharacteristic euler;
  double euler_contribution = 0;       // Δχ of the wall (euler_contribution())
  double connectivity_density_per_mm3 = 0;  // (1 - Δχ) / sample volume (BoneJ's Conn.D)
  Anisotropy anisotropy;
  BoxCounting box_counting;           // of the wall
  double ms_surface = 0, ms_thickness = 0, ms_euler = 0, ms_box_counting = 0;
};

// kInvalidArgument (check_volume, or: no wall, no lumen) naming the problem.
Result<VolumeMeasures> measure_volume(const VoxelVolume& v, const VolumeOptions& options = {});

}  // namespace wood3d::anatomy
