// SPDX-License-Identifier: AGPL-3.0-or-later
// `wood3d`: the command-line face of the appliance. Each subcommand parses
// its arguments here and calls a library function that returns a Status; the
// error is printed once, here, with a non-zero exit.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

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
  return 0;
}
