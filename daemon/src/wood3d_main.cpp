// SPDX-License-Identifier: AGPL-3.0-or-later
// `wood3d`: the command-line face of the appliance. Each subcommand parses
// its arguments here and calls a library function that returns a Status; the
// error is printed once, here, with a non-zero exit.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "wood3d/daemon/ctl_command.h"
#include "wood3d/daemon/process_command.h"
#include "wood3d/daemon/simulate_command.h"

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
                       "white_balance, vignetting, noise, defocus, defects");
  simulate->add_flag("--clean", clean, "Switch every disturbance off (same as --disable all)");
  simulate->add_option("--press-interval-ms", sim.press_interval_ms, "Virtual time between pedal presses")
      ->default_val(2000);

  wood3d::cli::ProcessOptions proc;
  std::string colour = "stain", threshold = "otsu", motion = "similarity", roi, spacing;
  double th1 = 0, th2 = 0;
  bool no_prefilter = false;
  CLI::App* process = app.add_subcommand("process", "Register and segment a directory of sections into a volume");
  process->add_option("--input", proc.input, "Directory of section images (png, tif, jpg, bmp; natural order)")
      ->required();
  process->add_option("--output", proc.output, "Output directory (created; must not exist unless --force)")->required();
  process->add_flag("--force", proc.force, "Replace an existing output directory");
  process->add_flag("--skip-bad", proc.skip_bad, "Skip unreadable images and size mismatches (listed in report.json)");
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
  process->add_option("--roi", roi, "x,y,w,h: region of the reference frame in the volume (default: all)");
  process->add_option("--bin", proc.pipeline.bin, "In-plane binning of the volume")->capture_default_str();
  process->add_option("--spacing", spacing, "sx,sy,sz: pixel size and section thickness in um (default 0.47,0.47,15)");
  process->add_option("--keyframe-interval", proc.pipeline.keyframe_interval,
                      "Sections between registration keyframes")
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
  return 0;
}
