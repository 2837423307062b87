// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/quality.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "wood3d/base/file_util.h"

namespace wood3d::mesh {
namespace {

constexpr double kPi = 3.14159265358979323846;

using Vec = std::array<double, 3>;
Vec sub(const Point3& a, const Point3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec cross(const Vec& a, const Vec& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec& a) { return std::sqrt(dot(a, a)); }

// The three neighbours of each hex corner, ordered so that a correctly
// numbered hex (bottom face counter-clockwise from +z, then top) gives a
// positive determinant at every corner.
constexpr int kHexCorner[8][3] = {{1, 3, 4}, {2, 0, 5}, {3, 1, 6}, {0, 2, 7},
                                  {7, 5, 0}, {4, 6, 1}, {5, 7, 2}, {6, 4, 3}};

}  // namespace

double hex_scaled_jacobian(const Mesh& mesh, std::span<const NodeId> el) {
  double worst = 1.0;
  for (const auto& c : kHexCorner) {
    const Point3& o = mesh.node(el[static_cast<std::size_t>(&c - kHexCorner)]);
    const Vec a = sub(mesh.node(el[static_cast<std::size_t>(c[0])]), o);
    const Vec b = sub(mesh.node(el[static_cast<std::size_t>(c[1])]), o);
    const Vec d = sub(mesh.node(el[static_cast<std::size_t>(c[2])]), o);
    const double lengths = norm(a) * norm(b) * norm(d);
    const double j = lengths > 0 ? dot(a, cross(b, d)) / lengths : -1.0;  // a collapsed edge is as bad as it gets
    worst = std::min(worst, j);
  }
  return worst;
}

namespace {

struct TetMeasures {
  double radius_edge;
  double min_dihedral_degrees;
};

TetMeasures tet_measures(const Point3& p0, const Point3& p1, const Point3& p2, const Point3& p3) {
  const Point3* p[4] = {&p0, &p1, &p2, &p3};
  const Vec a = sub(p1, p0), b = sub(p2, p0), c = sub(p3, p0);
  const double six_v = dot(a, cross(b, c));
  double shortest = std::numeric_limits<double>::infinity();
  double min_angle = 180.0;
  static constexpr int kEdges[6][4] = {{0, 1, 2, 3}, {0, 2, 1, 3}, {0, 3, 1, 2},
                                       {1, 2, 0, 3}, {1, 3, 0, 2}, {2, 3, 0, 1}};
  for (const auto& e : kEdges) {
    const Point3& i = *p[e[0]];
    const Vec axis = sub(*p[e[1]], i);
    const double len = norm(axis);
    shortest = std::min(shortest, len);
    if (len == 0) {
      min_angle = 0;
      continue;
    }
    const Vec u0 = sub(*p[e[2]], i), v0 = sub(*p[e[3]], i);
    // The dihedral angle at edge ij is the angle between the parts of ik and
    // il perpendicular to ij.
    const double ku = dot(u0, axis) / (len * len), kv = dot(v0, axis) / (len * len);
    const Vec u{u0[0] - ku * axis[0], u0[1] - ku * axis[1], u0[2] - ku * axis[2]};
    const Vec v{v0[0] - kv * axis[0], v0[1] - kv * axis[1], v0[2] - kv * axis[2]};
    const double nu = norm(u), nv = norm(v);
    const double cosine = nu > 0 && nv > 0 ? std::clamp(dot(u, v) / (nu * nv), -1.0, 1.0) : 1.0;
    min_angle = std::min(min_angle, std::acos(cosine) * 180.0 / kPi);
  }
  if (six_v == 0 || shortest == 0) return {std::numeric_limits<double>::infinity(), 0.0};
  // Circumcentre relative to p0: (|a|^2 b x c + |b|^2 c x a + |c|^2 a x b) / (2 a . (b x c)).
  const Vec bc = cross(b, c), ca = cross(c, a), ab = cross(a, b);
  const double aa = dot(a, a), bb = dot(b, b), cc = dot(c, c);
  const Vec centre{(aa * bc[0] + bb * ca[0] + cc * ab[0]) / (2 * six_v),
                   (aa * bc[1] + bb * ca[1] + cc * ab[1]) / (2 * six_v),
                   (aa * bc[2] + bb * ca[2] + cc * ab[2]) / (2 * six_v)};
  return {norm(centre) / shortest, min_angle};
}

Distribution distribute(std::vector<double> values, double low, double high, std::size_t bins) {
  Distribution d;
  d.histogram_low = low;
  d.histogram_high = high;
  d.histogram.assign(bins, 0);
  d.count = values.size();
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  d.min = values.front();
  d.max = values.back();
  d.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
  auto pct = [&](double q) {
    const auto i = static_cast<std::size_t>(std::floor(q * static_cast<double>(values.size() - 1) + 0.5));
    return values[std::min(i, values.size() - 1)];
  };
  d.p01 = pct(0.01);
  d.p05 = pct(0.05);
  d.p50 = pct(0.50);
  d.p95 = pct(0.95);
  d.p99 = pct(0.99);
  for (double v : values) {
    double t = (v - low) / (high - low) * static_cast<double>(bins);
    if (!std::isfinite(t)) t = v < low ? 0 : static_cast<double>(bins - 1);
    const auto b = static_cast<std::size_t>(std::clamp(t, 0.0, static_cast<double>(bins - 1)));
    ++d.histogram[b];
  }
  return d;
}

// Union-find over node ids, with path halving.
class NodeComponents {
 public:
  explicit NodeComponents(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), std::size_t{0}); }
  std::size_t find(std::size_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void join(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::size_t> parent_;
};

nlohmann::json to_json(const Distribution& d) {
  return {{"count", d.count}, {"min", d.min},   {"max", d.max},   {"mean", d.mean},
          {"p01", d.p01},     {"p05", d.p05},   {"p50", d.p50},   {"p95", d.p95},
          {"p99", d.p99},     {"histogram", {{"low", d.histogram_low}, {"high", d.histogram_high},
                                             {"counts", d.histogram}}}};
}

std::string number_text(double v, const char* format) {
  char tmp[32];
  std::snprintf(tmp, sizeof tmp, format, v);
  return tmp;
}

// Bars, axes with `ticks` + 1 labelled ticks, a title, a summary line and a
// red line at the acceptance limit `mark`.
cv::Mat draw_histogram(const Distribution& d, const std::string& title, const std::string& x_label,
                       const std::string& summary, const char* tick_format, int ticks, double mark) {
  const int width = 900, height = 560, left = 90, right = 30, top = 70, bottom = 80;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int plot_w = width - left - right, plot_h = height - top - bottom;
  const std::size_t peak = d.histogram.empty() ? 0 : *std::max_element(d.histogram.begin(), d.histogram.end());
  const double y_max = std::max<double>(1.0, static_cast<double>(peak));
  const cv::Scalar black(0, 0, 0), grey(200, 200, 200), bar(180, 110, 40);
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  for (int k = 0; k <= 4; ++k) {  // y grid and labels
    const int y = top + plot_h - plot_h * k / 4;
    cv::line(img, {left, y}, {left + plot_w, y}, grey, 1);
    cv::putText(img, std::to_string(static_cast<long long>(std::llround(y_max * k / 4))), {8, y + 5}, font, 0.45,
                black, 1, cv::LINE_AA);
  }
  const auto bins = static_cast<int>(d.histogram.size());
  for (int i = 0; i < bins; ++i) {
    const int x0 = left + plot_w * i / bins, x1 = left + plot_w * (i + 1) / bins;
    const int h = static_cast<int>(std::lround(static_cast<double>(d.histogram[static_cast<std::size_t>(i)]) /
                                               y_max * plot_h));
    if (h > 0) cv::rectangle(img, {x0 + 1, top + plot_h - h}, {x1 - 1, top + plot_h}, bar, cv::FILLED);
  }
  cv::line(img, {left, top + plot_h}, {left + plot_w, top + plot_h}, black, 2);
  cv::line(img, {left, top}, {left, top + plot_h}, black, 2);
  const double span = d.histogram_high - d.histogram_low;
  const int x_mark = left + static_cast<int>(std::lround((mark - d.histogram_low) / span * plot_w));
  cv::line(img, {x_mark, top}, {x_mark, top + plot_h}, cv::Scalar(0, 0, 220), 2);
  cv::putText(img, number_text(mark, tick_format), {x_mark + 4, top + 16}, font, 0.45, cv::Scalar(0, 0, 220), 1,
              cv::LINE_AA);
  for (int k = 0; k <= ticks; ++k) {  // x ticks
    const int x = left + plot_w * k / ticks;
    const double v = d.histogram_low + span * k / ticks;
    cv::line(img, {x, top + plot_h}, {x, top + plot_h + 6}, black, 1);
    cv::putText(img, number_text(v, tick_format), {x - 18, top + plot_h + 24}, font, 0.45, black, 1, cv::LINE_AA);
  }
  cv::putText(img, x_label, {left + plot_w / 2 - 120, height - 22}, font, 0.6, black, 1, cv::LINE_AA);
  cv::putText(img, "elements", {8, top - 14}, font, 0.5, black, 1, cv::LINE_AA);
  cv::putText(img, title, {left, 30}, font, 0.7, black, 2, cv::LINE_AA);
  cv::putText(img, summary, {left + 100, top - 14}, font, 0.45, black, 1, cv::LINE_AA);
  return img;
}

}  // namespace

QualityReport measure_quality(const Mesh& mesh) {
  QualityReport r;
  r.type = mesh.type;
  r.nodes = mesh.nodes.size();
  r.elements = mesh.element_count();
  r.ties = mesh.ties.size();
  NodeComponents components(mesh.nodes.size());
  std::vector<double> jacobians, ratios, dihedrals;
  for (std::size_t e = 0; e < r.elements; ++e) {
    const auto el = mesh.element(e);
    const double v = element_volume(mesh, e);
    r.volume += v;
    if (mesh.materials[e] == Material::kWall) {
      ++r.elements_wall;
      r.volume_wall += v;
    } else {
      ++r.elements_lumen;
      r.volume_lumen += v;
    }
    if (v <= 0) ++r.inverted;
    for (std::size_t k = 1; k < el.size(); ++k) {
      components.join(static_cast<std::size_t>(el[0] - 1), static_cast<std::size_t>(el[k] - 1));
    }
    if (mesh.type == ElementType::kHex8) {
      jacobians.push_back(hex_scaled_jacobian(mesh, el));
      if (jacobians.back() < 0.2) ++r.scaled_jacobian_below_0_2;
    } else {
      const TetMeasures m = tet_measures(mesh.node(el[0]), mesh.node(el[1]), mesh.node(el[2]), mesh.node(el[3]));
      ratios.push_back(m.radius_edge);
      dihedrals.push_back(m.min_dihedral_degrees);
    }
  }
  // A component is a set of elements that share nodes: count the distinct
  // roots of the elements' first nodes (unused nodes do not count).
  std::vector<char> seen(mesh.nodes.size(), 0);
  for (std::size_t e = 0; e < r.elements; ++e) {
    const std::size_t root = components.find(static_cast<std::size_t>(mesh.element(e)[0] - 1));
    if (!seen[root]) {
      seen[root] = 1;
      ++r.components;
    }
  }
  if (mesh.type == ElementType::kHex8) {
    r.scaled_jacobian = distribute(std::move(jacobians), -1.0, 1.0, 40);
  } else {
    const auto total = static_cast<double>(ratios.size());
    const auto good_ratio = std::count_if(ratios.begin(), ratios.end(), [](double q) { return q <= 2.0; });
    const auto good_angle = std::count_if(dihedrals.begin(), dihedrals.end(), [](double a) { return a >= 10.0; });
    r.fraction_radius_edge_at_most_2 = total > 0 ? static_cast<double>(good_ratio) / total : 0.0;
    r.fraction_min_dihedral_at_least_10 = total > 0 ? static_cast<double>(good_angle) / total : 0.0;
    r.radius_edge_ratio = distribute(std::move(ratios), 0.0, 4.0, 40);
    r.min_dihedral_degrees = distribute(std::move(dihedrals), 0.0, 90.0, 45);
  }
  return r;
}

std::string quality_json(const QualityReport& r) {
  nlohmann::json j = {
      {"element_type", element_type_name(r.type)},
      {"units", {{"length", "mm"}, {"volume", "mm^3"}}},
      {"nodes", r.nodes},
      {"elements", r.elements},
      {"elements_per_material", {{"WALL", r.elements_wall}, {"LUMEN", r.elements_lumen}}},
      {"volume", r.volume},
      {"volume_per_material", {{"WALL", r.volume_wall}, {"LUMEN", r.volume_lumen}}},
      {"inverted_elements", r.inverted},
      {"components", r.components},
      {"ties", r.ties},
  };
  if (r.type == ElementType::kHex8) {
    j["scaled_jacobian"] = to_json(r.scaled_jacobian);
    j["scaled_jacobian_below_0_2"] = r.scaled_jacobian_below_0_2;
  } else {
    j["radius_edge_ratio"] = to_json(r.radius_edge_ratio);
    j["min_dihedral_degrees"] = to_json(r.min_dihedral_degrees);
    j["fraction_radius_edge_at_most_2"] = r.fraction_radius_edge_at_most_2;
    j["fraction_min_dihedral_at_least_10"] = r.fraction_min_dihedral_at_least_10;
  }
  return j.dump(2) + "\n";
}

Status write_quality_report(const QualityReport& r, const std::filesystem::path& json,
                            const std::filesystem::path& png) {
  std::vector<std::uint8_t> encoded;
  try {
    cv::Mat img;
    if (r.type == ElementType::kHex8) {
      img = draw_histogram(r.scaled_jacobian, "Scaled Jacobian of " + std::to_string(r.elements) + " hexahedra",
                           "scaled Jacobian (min over corners)",
                           "min " + number_text(r.scaled_jacobian.min, "%.3f") + ", below 0.2: " +
                               std::to_string(r.scaled_jacobian_below_0_2),
                           "%.2f", 8, 0.2);
    } else {
      img = draw_histogram(r.min_dihedral_degrees,
                           "Minimum dihedral angle of " + std::to_string(r.elements) + " tetrahedra",
                           "min dihedral angle (degrees)",
                           "min " + number_text(r.min_dihedral_degrees.min, "%.1f") + " deg, >= 10 deg: " +
                               number_text(100.0 * r.fraction_min_dihedral_at_least_10, "%.2f") + " %",
                           "%.0f", 9, 10.0);
    }
    if (!cv::imencode(".png", img, encoded)) return io_error(png.string() + ": PNG encoding failed");
  } catch (const cv::Exception& e) {
    return io_error(png.string() + ": drawing the histogram failed: " + e.what());
  }
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(json, quality_json(r)));
  return write_file_atomically(png, std::span<const std::uint8_t>(encoded.data(), encoded.size()));
}

}  // namespace wood3d::mesh
