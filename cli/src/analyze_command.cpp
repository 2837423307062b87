// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/analyze_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "command_line.h"

#include "wood3d/base/file_util.h"
#include "wood3d/mesh/export.h"

namespace wood3d::cli {

namespace fs = std::filesystem;

Status run_analyze(const AnalyzeOptions& o, mesh::AnalysisResult* out) {
  auto axis = mesh::parse_test(o.test);
  if (!axis.is_ok()) return axis.status();
  if (o.mesh.extension() != ".inp") return invalid_argument("--mesh " + o.mesh.string() + ": CalculiX reads .inp meshes");
  if (!fs::exists(o.mesh)) return not_found("--mesh " + o.mesh.string() + ": no such file");
  mesh::AnalysisOptions a = o.analysis;
  a.axis = *axis;
  fs::path dir = o.output;
  if (dir.empty()) {
    dir = o.mesh;
    dir += ".analysis";
  }
  auto r = mesh::analyze(o.mesh, dir, a);
  if (!r.is_ok()) return r.status();

  // The displacement field on the mesh, for ParaView (the paper's Fig. 9, 10).
  mesh::Mesh& m = r->mesh;
  m.provenance.add("analysis", o.test + ", strain " + std::to_string(a.strain) + ", E " + std::to_string(a.modulus_mpa) +
                                   " MPa, nu " + std::to_string(a.poisson));
  mesh::ExportOptions eo;
  eo.point_fields.push_back(mesh::PointField{"displacement", r->displacement});
  if (Status s = mesh::write_mesh(m, mesh::Format::kVtu, dir / "displacement.vtu", eo); !s) return s;

  nlohmann::json j;
  j["mesh"] = o.mesh.string();
  j["test"] = o.test;
  j["units"] = "mm, MPa, N";
  j["strain"] = a.strain;
  j["solid_modulus_mpa"] = a.modulus_mpa;
  j["poisson"] = a.poisson;
  j["solver"] = a.solver;
  j["nodes"] = r->nodes;
  j["elements"] = r->elements;
  j["loaded_nodes"] = r->loaded_nodes;
  j["floating_components_held_fixed"] = r->floating_components;
  j["length_mm"] = r->length_mm;
  j["area_mm2"] = r->area_mm2;
  j["reaction_n"] = r->reaction_n;
  j["apparent_modulus_mpa"] = r->apparent_modulus_mpa;
  j["relative_modulus"] = r->relative_modulus;
  j["strain_energy_mj"] = r->strain_energy_mj;
  j["energy_modulus_mpa"] = r->energy_modulus_mpa;
  j["solver_seconds"] = r->solver_seconds;
  j["solver_warnings"] = r->solver_warnings;
  j["solver"] = r->solver;
  if (Status s = write_file_atomically(dir / "result.json", j.dump(2) + "\n"); !s) return s;
  if (out != nullptr) *out = std::move(*r);
  return Status::ok();
}


namespace {

void print_analysis(const AnalyzeOptions& o, const mesh::AnalysisResult& r) {
  std::printf("%s: reaction %.6g N on %.6g mm^2, apparent modulus %.6g MPa = %.4f x E_s (%zu elements, ccx %.1f s, "
              "%s solver, %zu warnings)\n",
              o.test.c_str(), r.reaction_n, r.area_mm2, r.apparent_modulus_mpa, r.relative_modulus, r.elements,
              r.solver_seconds, r.solver.c_str(), r.solver_warnings.size());
}

}  // namespace

Command add_analyze(CLI::App& app) {
  auto o = std::make_shared<AnalyzeOptions>();
  CLI::App* c = app.add_subcommand("analyze", "Compress a mesh in CalculiX and report its apparent modulus");
  c->add_option("--mesh", o->mesh, "Mesh in .inp (from wood3d mesh)")->required();
  c->add_option("--test", o->test, "compression-x | compression-y | compression-z")->capture_default_str();
  c->add_option("--strain", o->analysis.strain, "Compressive strain")->capture_default_str();
  c->add_option("--E", o->analysis.modulus_mpa, "Young's modulus of the cell wall, MPa")->capture_default_str();
  c->add_option("--nu", o->analysis.poisson, "Poisson's ratio of the cell wall")->capture_default_str();
  c->add_option("--output", o->output, "Directory for the deck and results (default: MESH.analysis)");
  c->add_option("--ccx", o->analysis.ccx, "The CalculiX binary")->capture_default_str();
  c->add_option("--solver", o->analysis.solver, "direct (exact) | iterative (faster, approximate)")->capture_default_str();
  return {c, [o] { return run_and_print(*o, run_analyze, print_analysis); }};
}

}  // namespace wood3d::cli
