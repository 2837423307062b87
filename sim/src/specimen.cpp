// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/sim/specimen.h"

#include <string>

#include "species.h"

namespace wood3d::sim {

const char* species_name(Species s) {
  switch (s) {
    case Species::kSpruce: return "spruce";
    case Species::kWalnut: return "walnut";
    case Species::kHoneycomb: return "honeycomb";
  }
  return "unknown";
}

Result<Species> parse_species(std::string_view name) {
  if (name == "spruce") return Species::kSpruce;
  if (name == "walnut") return Species::kWalnut;
  if (name == "honeycomb") return Species::kHoneycomb;
  return invalid_argument("unknown specimen '" + std::string(name) + "' (expected spruce, walnut or honeycomb)");
}

void SpecimenSlice::wall_distance_points(const double* xs, const double* ys, int n, float* out) const {
  for (int i = 0; i < n; ++i) out[i] = wall_distance(xs[i], ys[i]);
}

void SpecimenSlice::wall_distance_row(double x0, double y0, double dx, double dy, int n, float* out) const {
  for (int i = 0; i < n; ++i) out[i] = wall_distance(x0 + i * dx, y0 + i * dy);
}

std::unique_ptr<Specimen> make_specimen(Species species, std::uint64_t seed) {
  switch (species) {
    case Species::kSpruce: return make_spruce(seed);
    case Species::kWalnut: return make_walnut(seed);
    case Species::kHoneycomb: return make_honeycomb(HoneycombParams{});
  }
  return nullptr;
}

}  // namespace wood3d::sim
