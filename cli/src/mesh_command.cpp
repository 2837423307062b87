// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/mesh_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>

#include "command_line.h"

#include "wood3d/cli/process_command.h"

namespace wood3d::cli {

namespace {

void add_mesher_options(CLI::App* c, MeshOptions& o) {
  c->add_option("--refine", o.refine, "Elements per voxel edge: the same solid, a finer mesh (convergence)")->capture_default_str();
  c->add_flag("--lumen", o.lumen, "hex, tet: mesh the lumen too, as material LUMEN");
  c->add_flag("--quadratic", o.quadratic, "tet: 10-node tetrahedra");
  c->add_option("--max-edge", o.max_edge_um, "tet: largest edge wanted, um (0: no bound)")->capture_default_str();
  c->add_option("--max-level", o.max_level, "octree: coarsest leaf is 2^L voxels")->capture_default_str();
  c->add_option("--surface-level", o.surface_level,
                "octree: leaves at the solid's surface at most 2^L voxels (-1: no limit; 0: fine surface for bending)")
      ->capture_default_str();
  c->add_option("--balance", o.balance, "octree: 2:1 across faces (face) or across faces, edges and corners (full)")
      ->capture_default_str();
  c->add_flag("--c3d8i", o.incompatible_modes, "inp: hexahedra as C3D8I (no shear locking in bending)");
  c->add_flag("--orientation", o.orientation, "write *ORIENTATION: L along the stack, R and T in the plane");
  c->add_option("--smooth", o.smooth,
                "hex: N iterations of Taubin smoothing of the boundary (0: off); the mesh is then built whole "
                "in memory, not streamed layer by layer, and the ROI's box faces stay planar")
      ->capture_default_str();
  c->add_option("--smooth-min-jacobian", o.smooth_min_jacobian,
                "hex --smooth: moves that would bring an element's scaled Jacobian below this are cut back")
      ->capture_default_str();
}

void print_mesh_summary(const MeshOptions&, const MeshSummary& done) {
  std::printf("%s mesh: %zu nodes, %zu elements, components %zu -> %zu -> %zu (input, binned, mesh), volume %.6g mm^3 "
              "(voxels %.6g), %.1f s; report %s\n",
              done.type.c_str(), done.nodes, done.elements, done.components_input, done.components_before,
              done.components_after, done.mesh_volume_mm3, done.voxel_volume_mm3, done.seconds, done.report.c_str());
}

}  // namespace

Command add_mesh(CLI::App& app) {
  auto o = std::make_shared<MeshOptions>();
  CLI::App* c = app.add_subcommand("mesh", "Turn a label volume (volume.nrrd) into a finite element mesh");
  c->add_option("--volume", o->volume, "Label volume: uint8 NRRD, 0 = void, 1 = wall")->required();
  c->add_option("--type", o->type, "hex | tet | octree")->capture_default_str();
  c->add_option("--format", o->format, "inp | cdb | msh | vtu (default: from the output's extension)");
  c->add_option("--output", o->output, "Mesh file (written complete or not at all)")->required();
  auto roi_text = std::make_shared<std::string>();
  c->add_option("--roi", *roi_text, "x,y,w,h in volume voxels (default: all)");
  c->add_option("--bin", o->bin, "In-plane binning factor")->capture_default_str();
  c->add_option("--bin-rule", o->bin_rule, "preserve (thin walls survive) | majority")->capture_default_str();
  c->add_option("--subdivide", o->subdivide, "Layers per section (0: nearest to cubic voxels)")->capture_default_str();
  add_mesher_options(c, *o);
  c->add_option("--max-memory", o->max_memory_gib, "GiB; refuse meshes estimated above (0: 3/4 of available)");
  c->add_option("--label", o->wall_labels, "V[,V...]: the stored values that are wall (default: every nonzero value)")->delimiter(',');
  c->add_flag("--force", o->force, "Replace an existing output file");
  return {c, [o, roi_text] {
            if (!roi_text->empty()) {
              Result<pipeline::Roi> roi = parse_roi(*roi_text);
              if (!roi.is_ok()) return roi.status().with_context("--roi");
              o->roi = *roi;
            }
            return run_and_print(*o, run_mesh, print_mesh_summary);
          }};
}

}  // namespace wood3d::cli
