// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/tet_mesher.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <numeric>
#include <sstream>

#include "tetgen_adapter.h"
#include "wood3d/mesh/components.h"
#include "wood3d/mesh/surface.h"
#include "wood3d/mesh/well_composed.h"

namespace wood3d::mesh {

namespace {

// ---- the child's answer on a pipe: a status, then the mesh arrays -------

bool write_all(int fd, const void* data, std::size_t n) {
  const auto* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

void send_result(int fd, const Result<detail::TetgenResult>& r) {
  const std::int32_t code = r.is_ok() ? 0 : static_cast<std::int32_t>(r.status().code());
  write_all(fd, &code, sizeof code);
  if (!r.is_ok()) {
    const std::string& m = r.status().message();
    const std::uint64_t len = m.size();
    write_all(fd, &len, sizeof len);
    write_all(fd, m.data(), m.size());
    return;
  }
  const std::uint64_t np = r->points.size(), nt = r->tets.size(), nr = r->regions.size();
  write_all(fd, &np, sizeof np);
  write_all(fd, &nt, sizeof nt);
  write_all(fd, &nr, sizeof nr);
  write_all(fd, r->points.data(), np * sizeof(Point3));
  write_all(fd, r->tets.data(), nt * sizeof(std::int32_t));
  write_all(fd, r->regions.data(), nr * sizeof(std::int32_t));
}

Result<detail::TetgenResult> decode_result(const std::string& bytes) {
  std::size_t at = 0;
  auto take = [&](void* out, std::size_t n) {
    if (bytes.size() - at < n) return false;
    if (n == 0) return true;  // an empty vector's data() may be null, which memcpy may not be given
    std::memcpy(out, bytes.data() + at, n);
    at += n;
    return true;
  };
  std::int32_t code = 0;
  if (!take(&code, sizeof code)) return internal_error("TetGen's process ended without an answer");
  if (code != 0) {
    std::uint64_t len = 0;
    if (!take(&len, sizeof len) || len > bytes.size() - at) return internal_error("TetGen's error message was cut short");
    return Status(static_cast<ErrorCode>(code), bytes.substr(at, len));
  }
  std::uint64_t np = 0, nt = 0, nr = 0;
  if (!take(&np, sizeof np) || !take(&nt, sizeof nt) || !take(&nr, sizeof nr)) return internal_error("TetGen's answer was cut short");
  detail::TetgenResult r;
  if (np > bytes.size() / sizeof(Point3) || nt > bytes.size() / sizeof(std::int32_t) || nr > bytes.size() / sizeof(std::int32_t)) {
    return internal_error("TetGen's answer names more data than it holds");
  }
  r.points.resize(np);
  r.tets.resize(nt);
  r.regions.resize(nr);
  if (!take(r.points.data(), np * sizeof(Point3)) || !take(r.tets.data(), nt * sizeof(std::int32_t)) ||
      !take(r.regions.data(), nr * sizeof(std::int32_t))) {
    return internal_error("TetGen's answer was cut short");
  }
  return r;
}

// VmSize of this process in bytes (0 when /proc cannot tell).
std::size_t inherited_address_space() {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return 0;
  char line[256];
  std::size_t kib = 0;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    if (std::strncmp(line, "VmSize:", 7) == 0) { kib = std::strtoull(line + 7, nullptr, 10); break; }
  }
  std::fclose(f);
  return kib * 1024;
}

// Owns both ends of a pipe until they are handed over or closed.
struct Pipe {
  int fd[2] = {-1, -1};
  ~Pipe() {
    for (int f : fd) if (f >= 0) ::close(f);
  }
  void close_end(int k) {
    if (fd[k] >= 0) ::close(fd[k]);
    fd[k] = -1;
  }
};

Result<detail::TetgenResult> run_tetgen_isolated(const BoundarySurface& surface, const std::string& switches,
                                                 std::size_t memory_limit) {
  Pipe pipe;
  if (::pipe(pipe.fd) != 0) return io_error(std::string("pipe for TetGen: ") + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) return io_error(std::string("fork for TetGen: ") + std::strerror(errno));
  if (pid == 0) {
    // The child: limit memory, mesh, answer, and leave without running
    // the parent's atexit handlers or destructors.
    pipe.close_end(0);
    if (memory_limit > 0) {
      // The address space the child inherits counts against RLIMIT_AS:
      // the allowance comes on top of it.
      const std::size_t limit = inherited_address_space() + memory_limit;
      rlimit lim{limit, limit};
      ::setrlimit(RLIMIT_AS, &lim);
    }
    send_result(pipe.fd[1], detail::run_tetgen(surface, switches));
    ::_exit(0);
  }
  pipe.close_end(1);
  std::string bytes;
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(pipe.fd[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    bytes.append(buffer, static_cast<std::size_t>(n));
  }
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(wstatus)) {
    return Status(ErrorCode::kInternal, std::string("TetGen's process died of signal ") +
                                            std::to_string(WTERMSIG(wstatus)) + " (" + strsignal(WTERMSIG(wstatus)) +
                                            ")" + (memory_limit > 0 ? ", possibly at its memory limit" : ""));
  }
  return decode_result(bytes);
}

// Mid-edge nodes in Abaqus order: edges 12 23 31 14 24 34 (1-based corners).
void make_quadratic(Mesh& m) {
  std::map<std::pair<NodeId, NodeId>, NodeId> mid;
  std::vector<NodeId> conn;
  conn.reserve(m.element_count() * 10);
  static constexpr int kEdges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};
  for (std::size_t e = 0; e < m.element_count(); ++e) {
    const auto el = m.element(e);
    conn.insert(conn.end(), el.begin(), el.end());
    for (const auto& edge : kEdges) {
      NodeId a = el[static_cast<std::size_t>(edge[0])], b = el[static_cast<std::size_t>(edge[1])];
      if (a > b) std::swap(a, b);
      auto [it, fresh] = mid.emplace(std::make_pair(a, b), 0);
      if (fresh) {
        const Point3 pa = m.node(a), pb = m.node(b);
        m.nodes.push_back({(pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2});
        it->second = static_cast<NodeId>(m.nodes.size());
      }
      conn.push_back(it->second);
    }
  }
  m.type = ElementType::kTet10;
  m.connectivity.swap(conn);
}

std::string format_switches(const TetOptions& o) {
  std::ostringstream s;
  s << "pq" << o.max_radius_edge << "/" << o.min_dihedral_deg;
  if (o.max_edge_um > 0) s << "a" << std::pow(o.max_edge_um, 3) / (6.0 * std::sqrt(2.0));
  s << "Q";
  return s.str();
}

}  // namespace

Result<Mesh> tet_mesh(LabelGrid& grid, const TetOptions& options, TetReport* report) {
  if (Status s = check_voxel_size(grid.voxel); !s) return s;
  TetReport r;
  r.components_before = count_components(grid, 26);
  r.repaired_voxels = make_well_composed(grid);
  const std::size_t solid = grid.solid_count();
  if (solid == 0) return invalid_argument("the volume has no solid voxel: nothing to mesh");
  r.voxel_volume_mm3 = static_cast<double>(solid) * grid.voxel.x_um * grid.voxel.y_um * grid.voxel.z_um * 1e-9;
  if (options.with_lumen && solid == grid.labels.size()) return invalid_argument("--lumen: the volume has no lumen voxel");
  const BoundarySurface surface = options.with_lumen ? voxel_interfaces(grid) : voxel_boundary(grid);
  r.boundary_quads = surface.quads.size();
  if (surface.points.size() > static_cast<std::size_t>(INT32_MAX / 4)) {
    return invalid_argument("the boundary has " + std::to_string(surface.points.size()) +
                            " points, more than TetGen's int indices allow: bin the volume");
  }
  r.switches = format_switches(options);
  auto tg = options.isolate ? run_tetgen_isolated(surface, r.switches, options.memory_limit_bytes)
                            : detail::run_tetgen(surface, r.switches);
  if (!tg.is_ok()) return tg.status();

  Mesh m;
  m.type = ElementType::kTet4;
  m.nodes.reserve(tg->points.size());
  for (const auto& p : tg->points) m.nodes.push_back({p[0] / 1000.0, p[1] / 1000.0, p[2] / 1000.0});
  m.connectivity.reserve(tg->tets.size());
  for (std::size_t t = 0; t + 3 < tg->tets.size(); t += 4) {
    NodeId ids[4];
    for (std::size_t k = 0; k < 4; ++k) ids[k] = static_cast<NodeId>(tg->tets[t + k]) + 1;
    // Whatever orientation TetGen gives, the solvers want positive volume.
    const double v = tet_volume(m.nodes[static_cast<std::size_t>(ids[0] - 1)], m.nodes[static_cast<std::size_t>(ids[1] - 1)],
                                m.nodes[static_cast<std::size_t>(ids[2] - 1)], m.nodes[static_cast<std::size_t>(ids[3] - 1)]);
    if (v < 0) std::swap(ids[1], ids[2]);
    m.connectivity.insert(m.connectivity.end(), ids, ids + 4);
  }
  m.materials.assign(m.connectivity.size() / 4, Material::kWall);
  if (options.with_lumen) {
    if (tg->regions.size() != m.materials.size()) return internal_error("TetGen's region attributes do not match its tetrahedra");
    for (std::size_t t = 0; t < m.materials.size(); ++t) {
      const std::int32_t a = tg->regions[t];
      if (a != static_cast<std::int32_t>(Material::kWall) && a != static_cast<std::int32_t>(Material::kLumen)) {
        return internal_error("TetGen gave a tetrahedron region attribute " + std::to_string(a) + ", outside every seeded region");
      }
      m.materials[t] = static_cast<Material>(a);
    }
  }
  if (m.element_count() == 0) return internal_error("TetGen produced no tetrahedra");
  if (options.quadratic) make_quadratic(m);
  // Components and volume of the wall (the lumen fills the rest of the box).
  constexpr Material kWall = Material::kWall, kLumen = Material::kLumen;
  r.components_after = element_components(m, &kWall);
  r.mesh_volume_mm3 = mesh_volume(m, &kWall);
  if (options.with_lumen) r.lumen_volume_mm3 = mesh_volume(m, &kLumen);
  if (report != nullptr) *report = r;
  return m;
}

}  // namespace wood3d::mesh
