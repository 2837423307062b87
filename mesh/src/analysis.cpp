// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/mesh/analysis.h"

#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "wood3d/base/file_util.h"
#include "wood3d/mesh/inp_reader.h"

namespace wood3d::mesh {

namespace fs = std::filesystem;

Result<LoadAxis> parse_test(const std::string& name) {
  if (name == "compression-x") return LoadAxis::kX;
  if (name == "compression-y") return LoadAxis::kY;
  if (name == "compression-z") return LoadAxis::kZ;
  return invalid_argument("--test '" + name + "': expected compression-x, compression-y or compression-z");
}

namespace {

void write_nset(std::ostringstream& deck, const std::string& name, const std::vector<std::int64_t>& ids) {
  deck << "*NSET, NSET=" << name << "\n";
  for (std::size_t i = 0; i < ids.size(); ++i) deck << ids[i] << ((i % 16 == 15 || i + 1 == ids.size()) ? "\n" : ", ");
}

// Runs `ccx -i job` in `dir`, output to job.log; returns its exit status.
Result<int> run_ccx(const std::string& ccx, const fs::path& dir, int threads) {
  const fs::path log = fs::absolute(dir / "job.log");
  const pid_t pid = ::fork();
  if (pid < 0) return io_error(std::string("fork for ccx: ") + std::strerror(errno));
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0) ::_exit(126);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) { ::dup2(fd, 1); ::dup2(fd, 2); ::close(fd); }
    const std::string t = std::to_string(std::max(1, threads));
    ::setenv("OMP_NUM_THREADS", t.c_str(), 1);
    ::setenv("CCX_NPROC_EQUATION_SOLVER", t.c_str(), 1);
    ::execlp(ccx.c_str(), ccx.c_str(), "-i", "job", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) return device_error("ccx died of signal " + std::to_string(WTERMSIG(status)));
  return WEXITSTATUS(status);
}

// The load case of a mesh: its block, the node sets the deck names, and
// how the reaction is summed.
struct LoadCase {
  std::size_t axis = 0;  // loaded along this axis (0, 1, 2: x, y, z)
  Point3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};  // the block: the nodes' bounding box
  double tol = 0;
  std::vector<std::uint8_t> dependent;   // 1 for a node tied by *EQUATION (dense id)
  std::vector<std::int64_t> min_set[3];  // file ids on each minimum face (symmetry)
  std::vector<std::int64_t> loaded;      // file ids on the loaded (maximum) face
  std::vector<std::int64_t> floating;    // file ids of components held fixed, sorted
  std::unordered_map<std::int64_t, double> reaction_share;  // file id -> weight in the reaction
  std::vector<std::int64_t> reacting;    // its keys, sorted
};

Status check_options(const AnalysisOptions& o) {
  if (!(o.strain > 0.0) || o.strain >= 0.5) return invalid_argument("--strain " + std::to_string(o.strain) + ": expected a compressive strain in (0, 0.5)");
  if (!(o.modulus_mpa > 0.0)) return invalid_argument("--E " + std::to_string(o.modulus_mpa) + ": the modulus must be positive (MPa)");
  if (o.solver != "direct" && o.solver != "iterative") return invalid_argument("--solver '" + o.solver + "': expected direct or iterative");
  if (!(o.poisson > -1.0 && o.poisson < 0.5)) return invalid_argument("--nu " + std::to_string(o.poisson) + ": Poisson's ratio must lie in (-1, 0.5)");
  return Status::ok();
}

// The block and its face node sets (file ids), leaving out nodes tied by
// *EQUATION: their motion follows the corners they hang on, which are on
// the same face.
Status find_faces(const fs::path& mesh_inp, const InpContents& in, LoadCase& lc, AnalysisResult& r) {
  for (const auto& p : r.mesh.nodes) {
    for (std::size_t k = 0; k < 3; ++k) { lc.lo[k] = std::min(lc.lo[k], p[k]); lc.hi[k] = std::max(lc.hi[k], p[k]); }
  }
  const std::size_t a = lc.axis, b = (a + 1) % 3, c = (a + 2) % 3;
  const Point3 &lo = lc.lo, &hi = lc.hi;
  r.length_mm = hi[a] - lo[a];
  r.area_mm2 = (hi[b] - lo[b]) * (hi[c] - lo[c]);
  if (!(r.length_mm > 0.0) || !(r.area_mm2 > 0.0)) return invalid_argument(mesh_inp.string() + ": the mesh is flat");
  lc.tol = 1e-9 * std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  std::vector<std::uint8_t>& dependent = lc.dependent;
  dependent.assign(r.nodes + 1, 0);
  for (NodeId n : in.dependent_nodes) dependent[static_cast<std::size_t>(n)] = 1;
  for (std::size_t i = 0; i < r.nodes; ++i) {
    const auto& p = r.mesh.nodes[i];
    const std::int64_t id = in.file_node_ids[i];
    if (dependent[i + 1] != 0) continue;
    for (std::size_t k = 0; k < 3; ++k) if (p[k] <= lo[k] + lc.tol) lc.min_set[k].push_back(id);
    if (p[a] >= hi[a] - lc.tol) lc.loaded.push_back(id);
  }
  for (std::size_t k = 0; k < 3; ++k) {
    if (lc.min_set[k].empty()) return invalid_argument(mesh_inp.string() + ": no node on the minimum face of axis " + "xyz"[k]);
  }
  r.loaded_nodes = lc.loaded.size();
  return Status::ok();
}

// Components that no symmetry face holds in every direction would float
// (a singular stiffness matrix): they are held fixed and carry no load;
// components are independent, so the others' result is unchanged.
Status hold_floating(const fs::path& mesh_inp, const InpContents& in, LoadCase& lc, AnalysisResult& r) {
  const std::vector<std::uint8_t>& dependent = lc.dependent;
  std::vector<std::size_t> parent(r.nodes);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t e = 0; e < r.elements; ++e) {
    const auto el = r.mesh.element(e);
    const auto first = find(static_cast<std::size_t>(el[0] - 1));
    for (NodeId n : el) parent[find(static_cast<std::size_t>(n - 1))] = first;
  }
  std::vector<std::uint8_t> touches(r.nodes, 0);  // bit k: has a free node on min face k
  for (std::size_t i = 0; i < r.nodes; ++i) {
    if (dependent[i + 1] != 0) continue;
    for (std::size_t k = 0; k < 3; ++k) {
      if (r.mesh.nodes[i][k] <= lc.lo[k] + lc.tol) touches[find(i)] |= static_cast<std::uint8_t>(1u << k);
    }
  }
  std::vector<std::uint8_t> used(r.nodes, 0);
  for (NodeId n : r.mesh.connectivity) used[static_cast<std::size_t>(n - 1)] = 1;
  std::vector<std::uint8_t> counted(r.nodes, 0);
  for (std::size_t i = 0; i < r.nodes; ++i) {
    const std::size_t root = find(i);
    if (used[i] == 0 || touches[root] == 7) continue;
    if (counted[root] == 0) { counted[root] = 1; ++r.floating_components; }
    if (dependent[i + 1] == 0) lc.floating.push_back(in.file_node_ids[i]);
  }
  // Floating nodes leave the loaded and symmetry sets: they are fixed.
  std::vector<std::int64_t>& floating = lc.floating;
  std::sort(floating.begin(), floating.end());
  auto drop = [&](std::vector<std::int64_t>& set) {
    std::erase_if(set, [&](std::int64_t id) { return std::binary_search(floating.begin(), floating.end(), id); });
  };
  for (auto& set : lc.min_set) drop(set);
  drop(lc.loaded);
  r.loaded_nodes = lc.loaded.size();
  if (lc.loaded.empty()) return invalid_argument(mesh_inp.string() + ": no component reaches the loaded face and all three symmetry faces");
  return Status::ok();
}

// The reaction: ccx reports a node's own internal force as RF. A loaded
// node's reaction is its own plus the share, by the equation's weight, of
// every tied node that hangs on it (the equation passes that force on),
// wherever the tied node lies: a node one voxel inside the face, on the
// side of a coarse leaf that reaches the face, passes half its force on.
// (Summing only the face's nodes read the octree's in-plane moduli 15 %
// low on the honeycomb; the uniaxial z test was exact either way, as its
// inner nodes carry no force.)
void share_reactions(const InpContents& in, LoadCase& lc) {
  const std::unordered_set<std::int64_t> loaded_ids(lc.loaded.begin(), lc.loaded.end());
  for (std::int64_t id : lc.loaded) lc.reaction_share[id] = 1.0;
  const int dof = static_cast<int>(lc.axis) + 1;
  for (const InpEquation& eq : in.equations) {
    const auto& dep = eq.terms.front();
    if (dep.dof != dof) continue;
    double share = 0.0;
    for (std::size_t t = 1; t < eq.terms.size(); ++t) {
      const auto& term = eq.terms[t];
      const std::int64_t id = in.file_node_ids[static_cast<std::size_t>(term.node - 1)];
      if (term.dof == dof && loaded_ids.count(id) != 0) share += -term.coefficient / dep.coefficient;
    }
    if (share != 0.0) lc.reaction_share[in.file_node_ids[static_cast<std::size_t>(dep.node - 1)]] += share;
  }
  for (const auto& [id, w] : lc.reaction_share) lc.reacting.push_back(id);
  std::sort(lc.reacting.begin(), lc.reacting.end());
}

// The ccx deck: the mesh included, the node sets, the materials, symmetry
// on the minimum faces and the loaded face moved by the strain.
std::string write_deck(const fs::path& mesh_inp, const InpContents& in, const LoadCase& lc, const AnalysisOptions& o,
                       double length_mm) {
  const bool has_lumen = std::find(in.element_sets.begin(), in.element_sets.end(), "LUMEN") != in.element_sets.end();
  const bool has_wall = std::find(in.element_sets.begin(), in.element_sets.end(), "WALL") != in.element_sets.end();
  const std::size_t a = lc.axis;
  std::ostringstream deck;
  deck.precision(12);
  deck << "** wood3d analyze: uniaxial compression along " << "xyz"[a] << ", units mm, MPa, N\n"
       << "*INCLUDE, INPUT=" << fs::absolute(mesh_inp).string() << "\n";
  const char* names[3] = {"XMIN", "YMIN", "ZMIN"};
  for (std::size_t k = 0; k < 3; ++k) write_nset(deck, names[k], lc.min_set[k]);
  write_nset(deck, "LOADED", lc.loaded);
  write_nset(deck, "REACTING", lc.reacting);
  if (!lc.floating.empty()) write_nset(deck, "FLOATING", lc.floating);
  deck << "*MATERIAL, NAME=WOOD\n*ELASTIC\n" << o.modulus_mpa << ", " << o.poisson << "\n";
  if (has_lumen) {
    deck << "*MATERIAL, NAME=VOID\n*ELASTIC\n" << o.modulus_mpa * o.lumen_modulus_fraction << ", " << o.poisson << "\n"
         << "*SOLID SECTION, ELSET=LUMEN, MATERIAL=VOID\n";
  }
  deck << "*SOLID SECTION, ELSET=" << (has_wall ? "WALL" : "EALL") << ", MATERIAL=WOOD\n"
       << "*BOUNDARY\n";
  for (std::size_t k = 0; k < 3; ++k) deck << names[k] << ", " << k + 1 << ", " << k + 1 << ", 0.\n";
  if (!lc.floating.empty()) deck << "FLOATING, 1, 3, 0.\n";
  deck << "*STEP\n*STATIC" << (o.solver == "iterative" ? ", SOLVER=ITERATIVE CHOLESKY" : "") << "\n*BOUNDARY\nLOADED, " << a + 1 << ", " << a + 1 << ", " << -o.strain * length_mm << "\n"
       << "*NODE PRINT, NSET=REACTING\nRF\n"
       << "*NODE PRINT, NSET=NALL\nU\n"
       << "*EL PRINT, ELSET=EALL, TOTALS=ONLY\nELSE\n"
       << "*END STEP\n";
  return deck.str();
}

// Writes the deck, runs ccx on it and checks its log: the solver used, its
// time and warnings into r.
Status run_deck(const std::string& deck, const fs::path& work_dir, const AnalysisOptions& o, AnalysisResult& r) {
  if (Status s = write_file_atomically(work_dir / "job.inp", deck); !s) return s;
  const auto t0 = std::chrono::steady_clock::now();
  auto rc = run_ccx(o.ccx, work_dir, o.threads);
  if (!rc.is_ok()) return rc.status();
  auto log = read_file(work_dir / "job.log");
  if (*rc == 127) return not_found("'" + o.ccx + "' could not be started: install calculix-ccx");
  r.solver = o.solver;
  // SPOOLES' graph partitioner aborts on some octree systems ("fatal error
  // in GPart_makeYCmap", exit 255; seen on a spruce octree in x but not in
  // y): the system is sound, so solve it again iteratively and say so.
  if (*rc != 0 && o.solver == "direct" && log.is_ok() && log->find("fatal error in GPart") != std::string::npos) {
    std::string iterative = deck;
    iterative.replace(iterative.find("*STATIC\n"), 8, "*STATIC, SOLVER=ITERATIVE CHOLESKY\n");
    if (Status s = write_file_atomically(work_dir / "job.inp", iterative); !s) return s;
    rc = run_ccx(o.ccx, work_dir, o.threads);
    if (!rc.is_ok()) return rc.status();
    log = read_file(work_dir / "job.log");
    r.solver = "iterative (SPOOLES failed: fatal error in GPart_makeYCmap)";
  }
  r.solver_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::istringstream log_lines(log.is_ok() ? *log : std::string());
  std::string line;
  std::string errors;
  while (std::getline(log_lines, line)) {
    if (line.find("*WARNING") != std::string::npos) r.solver_warnings.push_back(line);
    if (line.find("*ERROR") != std::string::npos) errors += line + "\n";
  }
  if (*rc != 0 || !errors.empty()) {
    return device_error("ccx failed (exit " + std::to_string(*rc) + ") on " + (work_dir / "job.inp").string() + ": " +
                        (errors.empty() ? std::string("see job.log") : errors));
  }
  return Status::ok();
}

// The .dat read back: the reaction total, then one displacement line per
// node, and the strain energy.
Status read_back(const fs::path& dat_path, const InpContents& in, const LoadCase& lc, AnalysisResult& r) {
  auto dat = read_file(dat_path);
  if (!dat.is_ok()) return dat.status();
  std::istringstream lines(*dat);
  std::string line;
  enum { kNone, kForce, kDisp, kEnergy } section = kNone;
  bool have_energy = false;
  std::size_t forces_read = 0;
  double reaction = 0.0;
  const std::vector<std::int64_t>& order = in.file_node_ids;
  std::unordered_map<std::int64_t, std::size_t> dense;
  for (std::size_t i = 0; i < order.size(); ++i) dense[order[i]] = i;
  r.displacement.assign(r.nodes, Point3{0, 0, 0});
  std::size_t displaced = 0;
  while (std::getline(lines, line)) {
    if (line.find("forces (fx,fy,fz)") != std::string::npos) { section = kForce; continue; }
    if (line.find("displacements") != std::string::npos) { section = kDisp; continue; }
    if (line.find("total internal energy") != std::string::npos) { section = kEnergy; continue; }
    std::istringstream f(line);
    if (section == kForce) {
      std::int64_t id = 0;
      double v[3];
      if (f >> id >> v[0] >> v[1] >> v[2]) {
        const auto it = lc.reaction_share.find(id);
        if (it != lc.reaction_share.end()) { reaction += -v[lc.axis] * it->second; ++forces_read; }
      }
    } else if (section == kEnergy) {
      if (f >> r.strain_energy_mj) { have_energy = true; section = kNone; }
    } else if (section == kDisp) {
      std::int64_t id = 0;
      double u[3];
      if (f >> id >> u[0] >> u[1] >> u[2]) {
        const auto it = dense.find(id);
        if (it != dense.end()) { r.displacement[it->second] = {u[0], u[1], u[2]}; ++displaced; }
      }
    }
  }
  if (forces_read != lc.reacting.size()) {
    return Status(ErrorCode::kCorrupt, dat_path.string() + ": forces for " + std::to_string(forces_read) +
                                           " of " + std::to_string(lc.reacting.size()) + " loaded and tied nodes");
  }
  if (!have_energy) return Status(ErrorCode::kCorrupt, dat_path.string() + ": no total internal energy");
  r.reaction_n = reaction;
  if (displaced != r.nodes) {
    return Status(ErrorCode::kCorrupt, dat_path.string() + ": displacements for " + std::to_string(displaced) +
                                           " of " + std::to_string(r.nodes) + " nodes");
  }
  return Status::ok();
}

// The moduli from the reaction and, as a check, from the strain energy.
void moduli(const AnalysisOptions& o, AnalysisResult& r) {
  r.apparent_modulus_mpa = r.reaction_n / (r.area_mm2 * o.strain);
  r.relative_modulus = r.apparent_modulus_mpa / o.modulus_mpa;
  // The same modulus from the work done: the loaded face moves by d against
  // the reaction F, and F d / 2 is the strain energy U (linear, the other
  // faces held by symmetry): E = 2 U / (strain^2 * volume of the box).
  r.energy_modulus_mpa = 2.0 * r.strain_energy_mj / (o.strain * o.strain * r.length_mm * r.area_mm2);
  const double mismatch = std::abs(r.energy_modulus_mpa - r.apparent_modulus_mpa) / std::abs(r.apparent_modulus_mpa);
  if (!(mismatch <= 1e-3)) {
    r.solver_warnings.push_back("wood3d: the reaction gives " + std::to_string(r.apparent_modulus_mpa) + " MPa but the strain energy " +
                                std::to_string(r.energy_modulus_mpa) + " MPa: the reaction misses a force");
  }
}

}  // namespace

Result<AnalysisResult> analyze(const fs::path& mesh_inp, const fs::path& work_dir, const AnalysisOptions& o) {
  WOOD3D_RETURN_IF_ERROR(check_options(o));
  auto contents = read_inp(mesh_inp);
  if (!contents.is_ok()) return contents.status();
  AnalysisResult r;
  r.mesh = std::move(contents->mesh);
  r.nodes = r.mesh.nodes.size();
  r.elements = r.mesh.element_count();

  LoadCase lc;
  lc.axis = static_cast<std::size_t>(o.axis);
  WOOD3D_RETURN_IF_ERROR(find_faces(mesh_inp, *contents, lc, r));
  WOOD3D_RETURN_IF_ERROR(hold_floating(mesh_inp, *contents, lc, r));
  share_reactions(*contents, lc);

  std::error_code ec;
  fs::create_directories(work_dir, ec);
  if (ec) return errno_status("create directory", work_dir, ec.value());
  WOOD3D_RETURN_IF_ERROR(run_deck(write_deck(mesh_inp, *contents, lc, o, r.length_mm), work_dir, o, r));
  WOOD3D_RETURN_IF_ERROR(read_back(work_dir / "job.dat", *contents, lc, r));
  moduli(o, r);
  return r;
}

}  // namespace wood3d::mesh
