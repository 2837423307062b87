// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/smoothing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "hex_boundary.h"
#include "wood3d/mesh/quality.h"

namespace wood3d::mesh {

namespace {

double distance(const Point3& a, const Point3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

// Compressed rows: the items of row i are items[offset[i] .. offset[i + 1]).
struct Rows {
  std::vector<std::size_t> offset;
  std::vector<std::size_t> items;
  std::span<const std::size_t> row(std::size_t i) const { return {items.data() + offset[i], offset[i + 1] - offset[i]}; }
};

// Rows from (row, item) pairs, each item once per row.
Rows make_rows(std::size_t rows, std::vector<std::pair<std::size_t, std::size_t>> pairs) {
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  Rows r;
  r.offset.assign(rows + 1, 0);
  r.items.reserve(pairs.size());
  for (const auto& [row, item] : pairs) {
    ++r.offset[row + 1];
    r.items.push_back(item);
  }
  for (std::size_t i = 1; i <= rows; ++i) r.offset[i] += r.offset[i - 1];
  return r;
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

Status check_options(const SmoothingOptions& o) {
  auto bad = [](const std::string& what) { return invalid_argument("smoothing: " + what); };
  if (o.iterations < 0 || o.iterations > 10000) return bad("iterations " + std::to_string(o.iterations) + ": expected 0 to 10000");
  if (!(o.lambda > 0 && o.lambda < 1)) return bad("lambda " + number(o.lambda) + ": expected 0 < lambda < 1");
  if (!(o.mu < -o.lambda && o.mu > -1)) return bad("mu " + number(o.mu) + ": expected -1 < mu < -lambda");
  if (!(o.min_scaled_jacobian > 0 && o.min_scaled_jacobian < 1)) {
    return bad("minimum scaled Jacobian " + number(o.min_scaled_jacobian) + ": expected 0 < J < 1");
  }
  if (!(o.max_offset > 0 && o.max_offset < 0.5)) return bad("max_offset " + number(o.max_offset) + ": expected 0 < f < 0.5");
  if (o.box) {
    for (std::size_t a = 0; a < 3; ++a) {
      if (!(std::isfinite((*o.box)[0][a]) && std::isfinite((*o.box)[1][a]) && (*o.box)[0][a] < (*o.box)[1][a])) {
        return bad("box " + std::string(1, static_cast<char>('x' + a)) + " from " + number((*o.box)[0][a]) + " to " +
                   number((*o.box)[1][a]) + " mm: expected finite, min below max");
      }
    }
  }
  return Status::ok();
}

// What the smoother knows about the mesh before it moves anything.
struct Setup {
  std::vector<std::size_t> movable;        // node indices (id - 1) that may move
  std::vector<std::array<bool, 3>> free;   // per movable node: the axes it may move along
  Rows neighbours;                          // per node: its surface neighbours
  Rows elements;                            // per node: the elements that use it
  double cap = 0;                           // the largest offset from the start, mm
};

// The box the ROI cut: the one given, or the nodes' bounding box.
std::array<Point3, 2> roi_box(const Mesh& mesh, const SmoothingOptions& o) {
  if (o.box) return *o.box;
  const double inf = std::numeric_limits<double>::infinity();
  std::array<Point3, 2> box = {Point3{inf, inf, inf}, Point3{-inf, -inf, -inf}};
  for (const Point3& p : mesh.nodes) {
    for (std::size_t a = 0; a < 3; ++a) {
      box[0][a] = std::min(box[0][a], p[a]);
      box[1][a] = std::max(box[1][a], p[a]);
    }
  }
  return box;
}

double shortest_edge(const Mesh& mesh) {
  double shortest = std::numeric_limits<double>::infinity();
  for (std::size_t e = 0; e < mesh.element_count(); ++e) {
    const auto el = mesh.element(e);
    // The twelve edges: bottom ring, top ring, the four verticals.
    for (std::size_t k = 0; k < 4; ++k) {
      shortest = std::min({shortest, distance(mesh.node(el[k]), mesh.node(el[(k + 1) % 4])),
                           distance(mesh.node(el[k + 4]), mesh.node(el[(k + 1) % 4 + 4])),
                           distance(mesh.node(el[k]), mesh.node(el[k + 4]))});
    }
  }
  return shortest;
}

// The box faces a point lies on: bit 2a on the min face of axis a, bit
// 2a + 1 on the max face. A node is on a box face when it is within a
// millionth of an edge of it: the mesher's coordinates and the box's are
// products of the same numbers, rounded perhaps differently.
struct BoxFaces {
  std::array<Point3, 2> box;
  double tolerance = 0;
  unsigned operator()(const Point3& p) const {
    unsigned faces = 0;
    for (std::size_t a = 0; a < 3; ++a) {
      if (std::abs(p[a] - box[0][a]) <= tolerance) faces |= 1u << (2 * a);
      if (std::abs(p[a] - box[1][a]) <= tolerance) faces |= 1u << (2 * a + 1);
    }
    return faces;
  }
};

Result<Setup> prepare(const Mesh& mesh, const SmoothingOptions& o, SmoothingReport& report) {
  auto boundary = hex_boundary(mesh);
  if (!boundary.is_ok()) return boundary.status();
  const std::size_t n = mesh.nodes.size();
  const double shortest = shortest_edge(mesh);
  const BoxFaces box_faces{roi_box(mesh, o), 1e-6 * shortest};

  // The surface to smooth: boundary faces not lying in one box face (those
  // are the ROI's cuts, flat by definition).
  std::vector<std::pair<std::size_t, std::size_t>> links;
  std::vector<std::uint8_t> on_surface(n, 0);
  for (const auto& q : boundary->quads) {
    unsigned common = ~0u;
    for (NodeId v : q) common &= box_faces(mesh.node(v));
    if (common != 0) continue;
    for (std::size_t k = 0; k < 4; ++k) {
      const auto a = static_cast<std::size_t>(q[k] - 1), b = static_cast<std::size_t>(q[(k + 1) % 4] - 1);
      links.emplace_back(a, b);
      links.emplace_back(b, a);
      on_surface[a] = 1;
    }
  }
  Setup s;
  s.neighbours = make_rows(n, std::move(links));
  s.cap = o.max_offset * shortest;
  for (std::size_t i = 0; i < n; ++i) {
    if (on_surface[i] == 0) continue;
    ++report.surface_nodes;
    const unsigned faces = box_faces(mesh.nodes[i]);
    std::array<bool, 3> free{};
    int free_axes = 0;
    for (std::size_t a = 0; a < 3; ++a) {
      free[a] = (faces & (3u << (2 * a))) == 0;
      free_axes += free[a] ? 1 : 0;
    }
    if (faces != 0) ++report.box_nodes;
    if (free_axes == 0 || boundary->non_manifold[i] != 0) {
      ++report.pinned_nodes;
      continue;
    }
    s.movable.push_back(i);
    s.free.push_back(free);
  }
  std::vector<std::pair<std::size_t, std::size_t>> uses;
  for (std::size_t e = 0; e < mesh.element_count(); ++e) {
    for (NodeId v : mesh.element(e)) {
      const auto i = static_cast<std::size_t>(v - 1);
      if (on_surface[i] != 0) uses.emplace_back(i, e);
    }
  }
  s.elements = make_rows(n, std::move(uses));
  return s;
}

double min_scaled_jacobian(const Mesh& mesh) {
  double worst = 1.0;
  for (std::size_t e = 0; e < mesh.element_count(); ++e) worst = std::min(worst, hex_scaled_jacobian(mesh, mesh.element(e)));
  return worst;
}

// One Laplacian step of `factor` on the movable nodes, all computed from the
// positions before the step, then the guard. The state before the step
// holds the limit everywhere, so undoing every move of a bad element's nodes
// gives it back its earlier, valid shape: the loop below ends.
class Stepper {
 public:
  Stepper(Mesh& mesh, const Setup& setup, double limit, SmoothingReport& report)
      : mesh_(mesh), setup_(setup), limit_(limit), report_(report), start_(setup.movable.size()),
        before_(setup.movable.size()), delta_(setup.movable.size()), level_(setup.movable.size()),
        slot_(mesh.nodes.size(), kNone), element_stamp_(mesh.element_count(), 0) {
    for (std::size_t k = 0; k < setup.movable.size(); ++k) {
      start_[k] = mesh.nodes[setup.movable[k]];
      slot_[setup.movable[k]] = k;
    }
  }

  void step(double factor) {
    const std::size_t m = setup_.movable.size();
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t i = setup_.movable[k];
      const Point3& p = mesh_.nodes[i];
      Point3 mean{0, 0, 0};
      const auto nb = setup_.neighbours.row(i);
      for (std::size_t j : nb) {
        for (std::size_t a = 0; a < 3; ++a) mean[a] += mesh_.nodes[j][a];
      }
      Point3 target = p;
      for (std::size_t a = 0; a < 3; ++a) {
        if (setup_.free[k][a]) target[a] += factor * (mean[a] / static_cast<double>(nb.size()) - p[a]);
      }
      // Keep within the cap around the start; the start lies on the node's
      // box planes, so the pulled-back point does too.
      const double off = distance(target, start_[k]);
      if (off > setup_.cap) {
        for (std::size_t a = 0; a < 3; ++a) target[a] = start_[k][a] + (target[a] - start_[k][a]) * setup_.cap / off;
      }
      before_[k] = p;
      for (std::size_t a = 0; a < 3; ++a) delta_[k][a] = target[a] - p[a];
    }
    moved_.clear();
    for (std::size_t k = 0; k < m; ++k) {
      if (delta_[k][0] == 0 && delta_[k][1] == 0 && delta_[k][2] == 0) continue;
      level_[k] = 0;
      place(k);
      moved_.push_back(k);
    }
    guard();
  }

  double largest_offset() const {
    double worst = 0;
    for (std::size_t k = 0; k < start_.size(); ++k) worst = std::max(worst, distance(mesh_.nodes[setup_.movable[k]], start_[k]));
    return worst;
  }
  std::size_t moved_nodes() const {
    std::size_t moved = 0;
    for (std::size_t k = 0; k < start_.size(); ++k) moved += mesh_.nodes[setup_.movable[k]] != start_[k] ? 1 : 0;
    return moved;
  }

 private:
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  static constexpr int kUndone = 3;  // full move, half, quarter, none

  void place(std::size_t k) {
    Point3& p = mesh_.nodes[setup_.movable[k]];
    if (level_[k] == kUndone) {
      p = before_[k];
      return;
    }
    const double scale = 1.0 / static_cast<double>(1 << level_[k]);
    for (std::size_t a = 0; a < 3; ++a) p[a] = before_[k][a] + scale * delta_[k][a];
  }

  // The elements below the limit among those that use a node of `nodes`.
  std::vector<std::size_t> bad_elements(const std::vector<std::size_t>& nodes) {
    ++stamp_;
    std::vector<std::size_t> bad;
    for (std::size_t k : nodes) {
      for (std::size_t e : setup_.elements.row(setup_.movable[k])) {
        if (element_stamp_[e] == stamp_) continue;
        element_stamp_[e] = stamp_;
        if (hex_scaled_jacobian(mesh_, mesh_.element(e)) < limit_) bad.push_back(e);
      }
    }
    return bad;
  }

  void guard() {
    std::vector<std::size_t> bad = bad_elements(moved_);
    std::vector<std::size_t> reduced;
    std::vector<std::uint8_t> in_round(setup_.movable.size(), 0);
    while (!bad.empty()) {
      reduced.clear();
      for (std::size_t e : bad) {
        for (NodeId v : mesh_.element(e)) {
          const std::size_t k = slot_[static_cast<std::size_t>(v - 1)];
          if (k == kNone || in_round[k] != 0 || level_[k] == kUndone || before_[k] == mesh_.nodes[setup_.movable[k]]) continue;
          in_round[k] = 1;
          ++level_[k];
          place(k);
          reduced.push_back(k);
        }
      }
      for (std::size_t k : reduced) in_round[k] = 0;
      bad = bad_elements(reduced);
    }
    for (std::size_t k : moved_) {
      if (level_[k] > 0) ++report_.moves_rejected;
      if (level_[k] == kUndone) ++report_.moves_undone;
    }
  }

  Mesh& mesh_;
  const Setup& setup_;
  double limit_;
  SmoothingReport& report_;
  std::vector<Point3> start_, before_, delta_;  // per movable node
  std::vector<int> level_;                      // per movable node: how far the guard cut this step's move
  std::vector<std::size_t> slot_;               // per node: its index among the movable, or kNone
  std::vector<std::size_t> moved_;              // movable indices moved in this step
  std::vector<std::uint64_t> element_stamp_;    // per element: the last check that measured it
  std::uint64_t stamp_ = 0;
};

}  // namespace

Result<SmoothingReport> smooth_boundary(Mesh& mesh, const SmoothingOptions& options) {
  if (mesh.type != ElementType::kHex8) {
    return invalid_argument(std::string("boundary smoothing needs a hexahedral (hex8) mesh, not ") + element_type_name(mesh.type));
  }
  if (!mesh.ties.empty()) {
    return invalid_argument("boundary smoothing: the mesh has " + std::to_string(mesh.ties.size()) +
                            " tied (hanging) nodes, as an octree mesh does; moving them would tear their ties: "
                            "smooth the uniform hex mesh");
  }
  if (Status s = check_options(options); !s) return s;
  if (mesh.element_count() == 0) return invalid_argument("boundary smoothing: the mesh has no elements");

  SmoothingReport report;
  const Material wall = Material::kWall;
  report.min_scaled_jacobian_before = min_scaled_jacobian(mesh);
  if (report.min_scaled_jacobian_before < options.min_scaled_jacobian) {
    return failed_precondition("boundary smoothing: the mesh already has an element of scaled Jacobian " +
                               number(report.min_scaled_jacobian_before) + ", below the limit " +
                               number(options.min_scaled_jacobian));
  }
  report.volume_before_mm3 = mesh_volume(mesh);
  report.wall_volume_before_mm3 = mesh_volume(mesh, &wall);
  auto setup = prepare(mesh, options, report);
  if (!setup.is_ok()) return setup.status();

  Stepper stepper(mesh, *setup, options.min_scaled_jacobian, report);
  for (int it = 0; it < options.iterations; ++it) {
    stepper.step(options.lambda);
    stepper.step(options.mu);
  }
  report.iterations = options.iterations;
  report.moved_nodes = stepper.moved_nodes();
  report.max_offset_mm = stepper.largest_offset();
  report.min_scaled_jacobian_after = min_scaled_jacobian(mesh);
  report.volume_after_mm3 = mesh_volume(mesh);
  report.wall_volume_after_mm3 = mesh_volume(mesh, &wall);
  return report;
}

}  // namespace wood3d::mesh
