// SPDX-License-Identifier: AGPL-3.0-or-later
#include "ring_profile.h"

#include <algorithm>
#include <cmath>

namespace wood3d::anatomy {
namespace {

// Count-weighted variance of the per-band mean lumen area (bands with at
// least two lumens).
double banded_variance(const std::vector<LumenMeasures>& lumens, double band_px, bool along_x) {
  std::vector<double> sum, n;
  for (const LumenMeasures& l : lumens) {
    if (l.vessel) continue;
    const auto b = static_cast<std::size_t>(std::max(0.0, (along_x ? l.cx_px : l.cy_px) / band_px));
    if (b >= sum.size()) sum.resize(b + 1, 0), n.resize(b + 1, 0);
    sum[b] += l.area_um2, n[b] += 1;
  }
  double total = 0, count = 0;
  for (std::size_t b = 0; b < sum.size(); ++b)
    if (n[b] >= 2) total += sum[b], count += n[b];
  if (count == 0) return 0;
  const double mean = total / count;
  double var = 0;
  for (std::size_t b = 0; b < sum.size(); ++b)
    if (n[b] >= 2) var += n[b] * std::pow(sum[b] / n[b] - mean, 2);
  return var / count;
}

}  // namespace

AxisChoice choose_radial_axis(const std::vector<LumenMeasures>& lumens, double band_px) {
  constexpr double kStandsOut = 1.2;
  const double vx = banded_variance(lumens, band_px, true), vy = banded_variance(lumens, band_px, false);
  AxisChoice c;
  if (vy > 0 && vx < vy / kStandsOut) {
    c.axis = RadialAxis::kY;
    c.evidence = vx > 0 ? vy / vx : INFINITY;
  } else {
    c.evidence = vy > 0 ? vx / vy : (vx > 0 ? INFINITY : 1.0);
  }
  return c;
}

std::vector<WoodBoundary> find_boundaries(const std::vector<LumenMeasures>& lumens, double bin_px, int extent_px) {
  const auto bins = static_cast<std::size_t>(std::ceil(extent_px / bin_px)) + 1;
  std::vector<double> n(bins, 0), late(bins, 0);
  for (const LumenMeasures& l : lumens) {
    if (l.vessel || !std::isfinite(l.mork)) continue;
    const auto b = static_cast<std::size_t>(std::clamp(l.radial_px / bin_px, 0.0, static_cast<double>(bins - 1)));
    n[b] += 1;
    if (l.mork >= 1) late[b] += 1;
  }
  std::vector<WoodBoundary> found;
  double last_pos = 0, last_frac = -1;
  for (std::size_t b = 0; b < bins; ++b) {
    double sn = 0, sl = 0;
    for (std::size_t k = b == 0 ? 0 : b - 1; k <= std::min(bins - 1, b + 1); ++k) sn += n[k], sl += late[k];
    if (sn == 0) continue;
    const double frac = sl / sn, pos = (static_cast<double>(b) + 0.5) * bin_px;
    if (last_frac >= 0 && (frac >= 0.5) != (last_frac >= 0.5)) {
      const double t = (0.5 - last_frac) / (frac - last_frac);
      const WoodBoundary w{last_pos + t * (pos - last_pos), frac >= 0.5};
      if (!found.empty() && w.position_px - found.back().position_px < 3 * bin_px) found.pop_back();
      else found.push_back(w);
    }
    last_pos = pos, last_frac = frac;
  }
  return found;
}

}  // namespace wood3d::anatomy
