// SPDX-License-Identifier: AGPL-3.0-or-later
#include "file_lattice.h"

#include <algorithm>
#include <cmath>

namespace wood3d::sim {

double DriftingLine::at(double z) const {
  return amplitude == 0 ? position : position + amplitude * std::sin(wavenumber * z + phase);
}

namespace {
constexpr double kBinUm = 1.0;
}

LatticeSlice::LatticeSlice(const FileLattice& lattice, double z) {
  const int bins = static_cast<int>(std::ceil(2 * kSpecimenHalfExtentUm / kBinUm)) + 1;
  files_.reserve(lattice.files.size());
  for (const LatticeFile& lf : lattice.files) {
    File f;
    f.y0 = static_cast<float>(lattice.y_boundaries[lf.boundary].at(z));
    f.y1 = static_cast<float>(lattice.y_boundaries[lf.boundary + 1].at(z));
    f.cells.reserve(lf.cells.size());
    std::vector<double> xs(lf.x_boundaries.size());
    for (std::size_t i = 0; i < xs.size(); ++i) xs[i] = lf.x_boundaries[i].at(z);
    const float half_h = 0.5f * (f.y1 - f.y0);
    for (const LatticeCell& lc : lf.cells) {
      Cell c;
      c.x0 = static_cast<float>(xs[lc.boundary]);
      c.x1 = static_cast<float>(xs[lc.boundary + 1]);
      float ox = lc.offset_x, oy = lc.offset_y;
      if (lc.drift_amp > 0) {
        const float zf = static_cast<float>(z);
        ox += lc.drift_amp * std::sin(lc.drift_k * zf + lc.drift_phase_x);
        oy += lc.drift_amp * std::sin(lc.drift_k * zf + lc.drift_phase_y);
      }
      c.cx = 0.5f * (c.x0 + c.x1) + ox;
      c.cy = 0.5f * (f.y0 + f.y1) + oy;
      float scale = 1.0f;
      if (lc.taper_half_length > 0) {
        scale = std::min(1.0f, std::fabs(static_cast<float>(z) - lc.taper_z) / lc.taper_half_length);
      }
      // The offset takes from one wall what it gives the other; the lumen
      // shrinks so that the thinner wall keeps 60 % of its thickness.
      const float keep_x = std::max(0.0f, std::fabs(ox) - 0.4f * lc.wall);
      const float keep_y = std::max(0.0f, std::fabs(oy) - 0.4f * lc.wall);
      c.hx = (0.5f * (c.x1 - c.x0) - lc.wall - keep_x) * scale;
      c.hy = (half_h - lc.wall - keep_y) * scale;
      c.radius = c.hx > 0 && c.hy > 0 ? lc.roundness * std::min(c.hx, c.hy) : 0.0f;
      f.cells.push_back(c);
    }
    // Bin b covers [origin + b, origin + b + 1): index of the first cell whose
    // box ends after the bin starts.
    f.x_index.resize(static_cast<std::size_t>(bins));
    std::size_t cell = 0;
    for (int b = 0; b < bins; ++b) {
      const double start = origin_ + b * kBinUm;
      while (cell + 1 < f.cells.size() && f.cells[cell].x1 <= start) ++cell;
      f.x_index[static_cast<std::size_t>(b)] = static_cast<std::uint16_t>(cell);
    }
    files_.push_back(std::move(f));
  }
  y_index_.resize(static_cast<std::size_t>(bins));
  std::size_t file = 0;
  for (int b = 0; b < bins; ++b) {
    const double start = origin_ + b * kBinUm;
    while (file + 1 < files_.size() && files_[file].y1 <= start) ++file;
    y_index_[static_cast<std::size_t>(b)] = static_cast<std::uint16_t>(file);
  }
}

int LatticeSlice::find_file(double y) const {
  const double rel = (y - origin_) / kBinUm;
  if (rel < 0 || rel >= static_cast<double>(y_index_.size())) return -1;
  int f = y_index_[static_cast<std::size_t>(rel)];
  const int last = static_cast<int>(files_.size()) - 1;
  while (f < last && files_[static_cast<std::size_t>(f)].y1 <= y) ++f;
  if (y < files_[static_cast<std::size_t>(f)].y0 || y >= files_[static_cast<std::size_t>(f)].y1) return -1;
  return f;
}

int LatticeSlice::find_cell(const File& f, double x) const {
  const double rel = (x - origin_) / kBinUm;
  if (rel < 0 || rel >= static_cast<double>(f.x_index.size())) return -1;
  int c = f.x_index[static_cast<std::size_t>(rel)];
  const int last = static_cast<int>(f.cells.size()) - 1;
  while (c < last && f.cells[static_cast<std::size_t>(c)].x1 <= x) ++c;
  const Cell& cell = f.cells[static_cast<std::size_t>(c)];
  if (x < cell.x0 || x >= cell.x1) return -1;
  return c;
}

inline float LatticeSlice::cell_distance(const Cell& c, float /*y0*/, float /*y1*/, double x, double y) {
  if (c.hx <= 0 || c.hy <= 0) return kFarInsideWall;  // closed (tapered or latewood) lumen
  // Signed distance to a rounded rectangle (the lumen), positive outside.
  const float qx = std::fabs(static_cast<float>(x) - c.cx) - (c.hx - c.radius);
  const float qy = std::fabs(static_cast<float>(y) - c.cy) - (c.hy - c.radius);
  const float ox = std::max(qx, 0.0f);
  const float oy = std::max(qy, 0.0f);
  const float outside = (ox > 0 && oy > 0) ? std::sqrt(ox * ox + oy * oy) : ox + oy;
  const float inside = std::min(std::max(qx, qy), 0.0f);
  return outside + inside - c.radius;
}

float LatticeSlice::distance(double x, double y) const {
  const int f = find_file(y);
  if (f < 0) return kFarInsideWall;
  const File& file = files_[static_cast<std::size_t>(f)];
  const int c = find_cell(file, x);
  if (c < 0) return kFarInsideWall;
  return cell_distance(file.cells[static_cast<std::size_t>(c)], file.y0, file.y1, x, y);
}

// Along a path of points that mostly stay in one cell from one to the next:
// the file and cell of the last point are tried first.
template <typename PointAt>
void LatticeSlice::distance_along(PointAt point_at, int n, float* out) const {
  const File* file = nullptr;
  const Cell* cell = nullptr;
  for (int i = 0; i < n; ++i) {
    double x, y;
    point_at(i, x, y);
    if (file == nullptr || y < file->y0 || y >= file->y1) {
      const int f = find_file(y);
      file = f < 0 ? nullptr : &files_[static_cast<std::size_t>(f)];
      cell = nullptr;
    }
    if (file == nullptr) {
      out[i] = kFarInsideWall;
      continue;
    }
    if (cell == nullptr || x < cell->x0 || x >= cell->x1) {
      const int c = find_cell(*file, x);
      cell = c < 0 ? nullptr : &file->cells[static_cast<std::size_t>(c)];
    }
    out[i] = cell == nullptr ? kFarInsideWall : cell_distance(*cell, file->y0, file->y1, x, y);
  }
}

void LatticeSlice::distance_row(double x0, double y0, double dx, double dy, int n, float* out) const {
  distance_along([&](int i, double& x, double& y) { x = x0 + i * dx, y = y0 + i * dy; }, n, out);
}

void LatticeSlice::distance_points(const double* xs, const double* ys, int n, float* out) const {
  distance_along([&](int i, double& x, double& y) { x = xs[i], y = ys[i]; }, n, out);
}

}  // namespace wood3d::sim
