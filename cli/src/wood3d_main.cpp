// SPDX-License-Identifier: AGPL-3.0-or-later
// `wood3d`: the command-line face of the appliance. Each subcommand parses
// its arguments here and calls a library function that returns a Status; the
// error is printed once, here, with a non-zero exit.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "wood3d/cli/analyze_command.h"
#include "wood3d/cli/anatomy_command.h"
#include "wood3d/cli/ctl_command.h"
#include "wood3d/cli/mesh_command.h"
#include "wood3d/cli/process_command.h"
#include "wood3d/cli/simulate_command.h"

namespace {

int report(const wood3d::Status& s) {
  if (s.is_ok()) return 0;
  std::fprintf(stderr, "wood3d: error: %s\n", s.to_string().c_str());
  return s.code() == wood3d::ErrorCode::kInvalidArgument ? 2 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wood3d: serial microscope sections of wood to finite element meshes"};
  app.require_subcommand(1);

  wood3d::cli::SimulateOptions sim;
  std::string specimen;
  std::string disable;
  bool clean = false;
  CLI::App* simulate = app.add_subcommand("simulate", "Run the simulated station and write a session with ground truth");
  simulate->add_option("--specimen", specimen, "spruce | walnut | honeycomb")->required();
  simulate->add_option("--sections", sim.sections, "Number of sections (pedal presses)")->required();
  simulate->add_option("--seed", sim.seed, "Seed: the same seed gives byte-identical files")->default_val(1);
  simulate->add_option("--output", sim.output, "Output directory (created; must not exist unless --force)")->required();
  simulate->add_flag("--force", sim.force, "Replace an existing output directory");
  simulate->add_option("--width", sim.width, "Image width in pixels")->default_val(1280);
  simulate->add_option("--height", sim.height, "Image height in pixels")->default_val(1024);
  simulate->add_option("--disable", disable,
                       "Comma-separated disturbances to switch off: all, motion, illumination, stain, "
                       "white_balance, vignetting, noise, defocus, defects, distortion");
  simulate->add_flag("--clean", clean, "Switch every disturbance off (same as --disable all)");
  simulate->add_option("--press-interval-ms", sim.press_interval_ms, "Virtual time between pedal presses")
      ->default_val(2000);

  wood3d::cli::ProcessOptions proc;
  std::string colour = "stain", threshold = "otsu", motion = "affine", deformation = "elastic", elastic = "incremental",
              roi, spacing;
  double th1 = 0, th2 = 0;
  bool no_prefilter = false;
  CLI::App* process = app.add_subcommand("process", "Register and segment a directory of sections into a volume");
  process->add_option("--input", proc.input, "Directory of section images (png, tif, jpg, bmp; natural order)")
      ->required();
  process->add_option("--output", proc.output, "Output directory (created; must not exist unless --force)")->required();
  process->add_flag("--force", proc.force, "Replace an existing output directory");
  process->add_flag("--skip-bad", proc.skip_bad, "Skip unreadable images and size mismatches (listed in report.json)");
  process->add_option("--max-pixels", proc.max_pixels,
                      "Largest image accepted, in pixels, decided from its header before decoding")
      ->capture_default_str()
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 40));
  process->add_option("--colour", colour, "stain | grey: stain density (default) or the plain grey conversion")
      ->capture_default_str();
  process->add_option("--input-gamma", proc.pipeline.input_gamma,
                      "Gamma the camera encoded the images with (Table I: 0.6; 1 for linear images)")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 5.0));
  process->add_option("--threshold", threshold, "otsu | binary | sauvola")->capture_default_str();
  CLI::Option* th1_opt = process->add_option("--th1", th1, "Binary filter: lower limit (default 0)");
  CLI::Option* th2_opt = process->add_option("--th2", th2, "Binary filter: upper limit (default mean + k sigma)");
  CLI::Option* k_opt = process->add_option("--k", proc.pipeline.threshold.k, "Binary filter: k of th2 = mean + k sigma")
                           ->capture_default_str();
  process->add_flag("--no-prefilter", no_prefilter, "Register the density image instead of the thresholded one");
  process->add_option("--motion", motion, "translation | rigid | similarity | affine")->capture_default_str();
  process->add_option("--deformation", deformation,
                      "none | elastic: a smooth field beyond the affine against the last good sections")
      ->capture_default_str();
  process->add_option("--elastic", elastic,
                      "incremental | global: global registers the whole stack first and centres every section's "
                      "field on the mean shape of all sections (two passes)")
      ->capture_default_str();
  process->add_option("--grid-spacing", proc.pipeline.elastic.grid_spacing_px, "Elastic: control point spacing, px")
      ->capture_default_str();
  process->add_option("--regularisation", proc.pipeline.elastic.regularisation,
                      "Elastic: bending weight relative to the data (larger: smoother)")
      ->capture_default_str();
  process->add_option("--window", proc.pipeline.elastic.window_sections,
                      "Elastic: the reference is the mean of this many last good sections")
      ->capture_default_str();
  process->add_option("--max-distortion-px", proc.pipeline.elastic.max_displacement_px,
                      "Elastic: a larger field beyond the affine is flagged as implausible")
      ->capture_default_str();
  process->add_option("--roi", roi, "x,y,w,h: region of the reference frame in the volume (default: all)");
  process->add_option("--bin", proc.pipeline.bin, "In-plane binning of the volume")->capture_default_str();
  process->add_option("--spacing", spacing, "sx,sy,sz: pixel size and section thickness in um (default 0.47,0.47,15)");
  process->add_option("--keyframe-interval", proc.pipeline.keyframe_interval,
                      "Sections between registration keyframes")
      ->capture_default_str();
  process->add_option("--unmoved-px", proc.pipeline.unmoved_px,
                      "Flag a section that moved less than this against the previous one (the same slide again; 0: off)")
      ->capture_default_str();

  wood3d::cli::CtlOptions ctl;
  CLI::App* ctl_cmd = app.add_subcommand("ctl", "Talk to a running wood3dd: status | start | stop | finish | sessions");
  ctl_cmd->add_option("command", ctl.command, "status | start | stop | finish | sessions")->required();
  ctl_cmd->add_option("--data-dir", ctl.data_dir, "the daemon's data directory (finds its URL and token there)");
  ctl_cmd->add_option("--url", ctl.url, "the daemon's control URL, e.g. http://127.0.0.1:8733");
  ctl_cmd->add_option("--token-file", ctl.token_file, "the daemon's token file");
  ctl_cmd->add_option("--species", ctl.species, "start: spruce | walnut | honeycomb");
  ctl_cmd->add_option("--specimen", ctl.specimen, "start: the specimen's name or label");
  ctl_cmd->add_option("--notes", ctl.notes, "start: free text kept with the session");

  wood3d::cli::MeshOptions mesh;
  CLI::App* mesh_cmd = app.add_subcommand("mesh", "Turn a label volume (volume.nrrd) into a finite element mesh");
  mesh_cmd->add_option("--volume", mesh.volume, "Label volume: uint8 NRRD, 0 = void, 1 = wall")->required();
  mesh_cmd->add_option("--type", mesh.type, "hex | tet | octree")->capture_default_str();
  mesh_cmd->add_option("--format", mesh.format, "inp | cdb | msh | vtu (default: from the output's extension)");
  mesh_cmd->add_option("--output", mesh.output, "Mesh file (written complete or not at all)")->required();
  mesh_cmd->add_option("--roi", mesh.roi, "x,y,w,h in volume voxels (default: all)");
  mesh_cmd->add_option("--bin", mesh.bin, "In-plane binning factor")->capture_default_str();
  mesh_cmd->add_option("--bin-rule", mesh.bin_rule, "preserve (thin walls survive) | majority")->capture_default_str();
  mesh_cmd->add_option("--subdivide", mesh.subdivide, "Layers per section (0: nearest to cubic voxels)")->capture_default_str();
  mesh_cmd->add_option("--refine", mesh.refine, "Elements per voxel edge: the same solid, a finer mesh (convergence)")
      ->capture_default_str();
  mesh_cmd->add_flag("--lumen", mesh.lumen, "hex, tet: mesh the lumen too, as material LUMEN");
  mesh_cmd->add_flag("--quadratic", mesh.quadratic, "tet: 10-node tetrahedra");
  mesh_cmd->add_option("--max-edge", mesh.max_edge_um, "tet: largest edge wanted, um (0: no bound)")->capture_default_str();
  mesh_cmd->add_option("--max-level", mesh.max_level, "octree: coarsest leaf is 2^L voxels")->capture_default_str();
  mesh_cmd->add_option("--surface-level", mesh.surface_level,
                       "octree: leaves at the solid's surface at most 2^L voxels (-1: no limit; 0: fine surface for bending)")
      ->capture_default_str();
  mesh_cmd->add_option("--balance", mesh.balance, "octree: 2:1 across faces (face) or across faces, edges and corners (full)")
      ->capture_default_str();
  mesh_cmd->add_flag("--c3d8i", mesh.incompatible_modes, "inp: hexahedra as C3D8I (no shear locking in bending)");
  mesh_cmd->add_flag("--orientation", mesh.orientation, "write *ORIENTATION: L along the stack, R and T in the plane");
  mesh_cmd->add_option("--smooth", mesh.smooth,
                       "hex: N iterations of Taubin smoothing of the boundary (0: off); the mesh is then built whole "
                       "in memory, not streamed layer by layer, and the ROI's box faces stay planar")
      ->capture_default_str();
  mesh_cmd->add_option("--smooth-min-jacobian", mesh.smooth_min_jacobian,
                       "hex --smooth: moves that would bring an element's scaled Jacobian below this are cut back")
      ->capture_default_str();
  mesh_cmd->add_option("--max-memory", mesh.max_memory_gib, "GiB; refuse meshes estimated above (0: 3/4 of available)");
  mesh_cmd->add_option("--label", mesh.wall_labels, "V[,V...]: the stored values that are wall (default: every nonzero value)")
      ->delimiter(',');
  mesh_cmd->add_flag("--force", mesh.force, "Replace an existing output file");

  wood3d::cli::AnalyzeOptions analyze;
  CLI::App* analyze_cmd = app.add_subcommand("analyze", "Compress a mesh in CalculiX and report its apparent modulus");
  analyze_cmd->add_option("--mesh", analyze.mesh, "Mesh in .inp (from wood3d mesh)")->required();
  analyze_cmd->add_option("--test", analyze.test, "compression-x | compression-y | compression-z")->capture_default_str();
  analyze_cmd->add_option("--strain", analyze.analysis.strain, "Compressive strain")->capture_default_str();
  analyze_cmd->add_option("--E", analyze.analysis.modulus_mpa, "Young's modulus of the cell wall, MPa")->capture_default_str();
  analyze_cmd->add_option("--nu", analyze.analysis.poisson, "Poisson's ratio of the cell wall")->capture_default_str();
  analyze_cmd->add_option("--output", analyze.output, "Directory for the deck and results (default: MESH.analysis)");
  analyze_cmd->add_option("--ccx", analyze.analysis.ccx, "The CalculiX binary")->capture_default_str();
  analyze_cmd->add_option("--solver", analyze.analysis.solver, "direct (exact) | iterative (faster, approximate)")->capture_default_str();

  wood3d::cli::PhantomOptions phantom;
  CLI::App* phantom_cmd = app.add_subcommand("phantom", "Write a simulated specimen's exact label volume as NRRD");
  phantom_cmd->add_option("--specimen", phantom.specimen, "spruce | walnut | honeycomb")->capture_default_str();
  phantom_cmd->add_option("--seed", phantom.seed, "Seed of the specimen")->capture_default_str();
  phantom_cmd->add_option("--size", phantom.size, "nx,ny,nz voxels")->capture_default_str();
  phantom_cmd->add_option("--voxel", phantom.voxel, "Voxel size x,y,z in um")->capture_default_str();
  phantom_cmd->add_option("--offset-x", phantom.offset_x_um, "Shift of the window along x, um")->capture_default_str();
  phantom_cmd->add_option("--offset-y", phantom.offset_y_um, "Shift of the window along y, um")->capture_default_str();
  phantom_cmd->add_option("--output", phantom.output, "NRRD file")->required();
  phantom_cmd->add_flag("--force", phantom.force, "Replace an existing file");

  wood3d::cli::AnatomyOptions anatomy;
  CLI::App* anatomy_cmd = app.add_subcommand("anatomy", "Wood anatomy per section: porosity, cells, walls, Mork, vessels");
  anatomy_cmd->add_option("--input", anatomy.input, "A `wood3d process` output directory or a label NRRD")->required();
  anatomy_cmd->add_option("--output", anatomy.output, "Directory for anatomy.json and sections.csv (created)")->required();
  anatomy_cmd->add_option("--roi", anatomy.roi, "x,y,w,h in section pixels (default: the whole section)");
  anatomy_cmd->add_option("--radial-axis", anatomy.radial_axis, "x | y | auto (decided on the middle section)")
      ->capture_default_str();
  anatomy_cmd->add_option("--vessel-min-diameter", anatomy.vessel_min_diameter_um,
                          "Lumens of this equal-area diameter (um) and more are vessels")
      ->capture_default_str();
  anatomy_cmd->add_flag("--force", anatomy.force, "Replace an existing output directory");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  if (simulate->parsed()) {
    wood3d::Result<wood3d::sim::Species> species = wood3d::sim::parse_species(specimen);
    if (!species.is_ok()) return report(species.status().with_context("--specimen"));
    sim.species = *species;
    if (clean) disable = "all," + disable;
    if (wood3d::Status s = wood3d::cli::disable_disturbances(disable, &sim.disturbances); !s.is_ok()) return report(s);
    sim.progress = ::isatty(STDERR_FILENO) != 0;
    const wood3d::Status s = wood3d::cli::run_simulate(sim);
    if (s.is_ok()) std::printf("wrote %d sections of %s to %s\n", sim.sections, specimen.c_str(), sim.output.c_str());
    return report(s);
  }
  if (process->parsed()) {
    wood3d::pipeline::PipelineConfig& c = proc.pipeline;
    wood3d::Result<wood3d::pipeline::ColourMode> cm = wood3d::pipeline::parse_colour_mode(colour);
    if (!cm.is_ok()) return report(cm.status().with_context("--colour"));
    c.colour = *cm;
    wood3d::Result<wood3d::pipeline::ThresholdMethod> tm = wood3d::pipeline::parse_threshold_method(threshold);
    if (!tm.is_ok()) return report(tm.status().with_context("--threshold"));
    c.threshold.method = *tm;
    if ((th1_opt->count() > 0 || th2_opt->count() > 0 || k_opt->count() > 0) &&
        c.threshold.method != wood3d::pipeline::ThresholdMethod::kBinary)
      return report(wood3d::invalid_argument("--th1, --th2 and --k set the binary filter: use them with --threshold binary"));
    if (th1_opt->count() > 0) c.threshold.th1 = th1;
    if (th2_opt->count() > 0) c.threshold.th2 = th2;
    wood3d::Result<wood3d::pipeline::MotionModel> mm = wood3d::pipeline::parse_motion_model(motion);
    if (!mm.is_ok()) return report(mm.status().with_context("--motion"));
    c.motion = *mm;
    wood3d::Result<wood3d::pipeline::Deformation> dm = wood3d::pipeline::parse_deformation(deformation);
    if (!dm.is_ok()) return report(dm.status().with_context("--deformation"));
    c.elastic.mode = *dm;
    if (elastic != "incremental" && elastic != "global")
      return report(wood3d::invalid_argument("--elastic '" + elastic + "': expected incremental or global"));
    proc.elastic_global = elastic == "global";
    if (proc.elastic_global && c.elastic.mode == wood3d::pipeline::Deformation::kNone)
      return report(wood3d::invalid_argument("--elastic global needs the elastic stage: not with --deformation none"));
    c.prefilter = !no_prefilter;
    if (!roi.empty()) {
      wood3d::Result<wood3d::pipeline::Roi> r = wood3d::cli::parse_roi(roi);
      if (!r.is_ok()) return report(r.status());
      c.roi = *r;
    }
    if (!spacing.empty()) {
      wood3d::Result<wood3d::pipeline::Spacing> sp = wood3d::cli::parse_spacing(spacing);
      if (!sp.is_ok()) return report(sp.status());
      c.spacing = *sp;
    }
    proc.progress = ::isatty(STDERR_FILENO) != 0;
    wood3d::cli::ProcessSummary done;
    const wood3d::Status s = wood3d::cli::run_process(proc, &done);
    if (s.is_ok())
      std::printf("processed %d sections (%d ok, %d low confidence, %d failed; %zu files skipped) into %s: volume %dx%dx%d\n",
                  done.sections, done.ok, done.low_confidence, done.failed, done.skipped.size(),
                  proc.output.c_str(), done.volume_width, done.volume_height, done.volume_depth);
    return report(s);
  }
  if (ctl_cmd->parsed()) return report(wood3d::cli::run_ctl(ctl));
  if (mesh_cmd->parsed()) {
    wood3d::cli::MeshSummary done;
    const wood3d::Status s = wood3d::cli::run_mesh(mesh, &done);
    if (s.is_ok())
      std::printf("%s mesh: %zu nodes, %zu elements, components %zu -> %zu -> %zu (input, binned, mesh), volume %.6g mm^3 (voxels %.6g), %.1f s; report %s\n",
                  done.type.c_str(), done.nodes, done.elements, done.components_input, done.components_before, done.components_after,
                  done.mesh_volume_mm3, done.voxel_volume_mm3, done.seconds, done.report.c_str());
    return report(s);
  }
  if (analyze_cmd->parsed()) {
    wood3d::mesh::AnalysisResult r;
    const wood3d::Status s = wood3d::cli::run_analyze(analyze, &r);
    if (s.is_ok())
      std::printf("%s: reaction %.6g N on %.6g mm^2, apparent modulus %.6g MPa = %.4f x E_s (%zu elements, ccx %.1f s, %s solver, %zu warnings)\n",
                  analyze.test.c_str(), r.reaction_n, r.area_mm2, r.apparent_modulus_mpa, r.relative_modulus, r.elements,
                  r.solver_seconds, r.solver.c_str(), r.solver_warnings.size());
    return report(s);
  }
  if (anatomy_cmd->parsed()) {
    wood3d::cli::AnatomySummary done;
    const wood3d::Status s = wood3d::cli::run_anatomy(anatomy, &done);
    if (s.is_ok())
      std::printf("measured %d sections (radial axis %s): porosity %.3f, %.0f cells/mm^2 (means), %.1f ms per section; wrote %s\n",
                  done.sections, done.radial_axis.c_str(), done.porosity_mean, done.cell_density_mean_per_mm2,
                  done.ms_per_section, anatomy.output.c_str());
    return report(s);
  }
  if (phantom_cmd->parsed()) {
    const wood3d::Status s = wood3d::cli::run_phantom(phantom);
    if (s.is_ok()) std::printf("wrote %s (%s)\n", phantom.output.c_str(), phantom.specimen.c_str());
    return report(s);
  }
  return 0;
}
