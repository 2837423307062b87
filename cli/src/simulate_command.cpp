// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/simulate_command.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "command_line.h"

#include "wood3d/acquisition/capture_cycle.h"
#include "wood3d/acquisition/press_detector.h"
#include "wood3d/acquisition/session_store.h"
#include "wood3d/acquisition/settings_json.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/interrupt_guard.h"
#include "wood3d/base/log.h"
#include "wood3d/base/staged_directory.h"
#include "wood3d/base/text.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/report/json_forms.h"
#include "wood3d/sim/random.h"
#include "wood3d/sim/sim_station.h"
#include "wood3d/sim/virtual_clock.h"

namespace wood3d::cli {
namespace {

using report::affine_json;
using report::conditions_json;
using report::disturbances_json;

namespace fs = std::filesystem;
using nlohmann::ordered_json;

// NNNN, as the sections are named everywhere (acquisition::SessionStore).
std::string section_name(int index) { return acquisition::SessionStore::section_stem(index); }

bool any_set(const ImageU8& mask) {
  for (std::uint8_t v : mask.pixels)
    if (v != 0) return true;
  return false;
}

Status validate(const SimulateOptions& o) {
  if (o.sections < 1 || o.sections > 100000)
    return invalid_argument("--sections = " + std::to_string(o.sections) + ": must be in 1..100000");
  if (o.width < 64 || o.width > 8192) return invalid_argument("--width = " + std::to_string(o.width) + ": must be in 64..8192");
  if (o.height < 64 || o.height > 8192)
    return invalid_argument("--height = " + std::to_string(o.height) + ": must be in 64..8192");
  if (o.press_interval_ms < 100 || o.press_interval_ms > 600000)
    return invalid_argument("--press-interval-ms = " + std::to_string(o.press_interval_ms) + ": must be in 100..600000");
  if (o.output.empty()) return invalid_argument("--output: a directory is required");
  return Status::ok();
}

}  // namespace

const std::vector<std::string>& disturbance_switch_names() {
  static const std::vector<std::string> names = {"motion", "illumination", "stain",   "white_balance",
                                                 "vignetting", "noise",    "defocus", "defects"};
  return names;
}

Status disable_disturbances(const std::string& list, sim::Disturbances* d) {
  for (const std::string_view field : split(list, ',')) {
    const std::string name(field);
    if (name.empty()) continue;
    if (name == "all") *d = sim::Disturbances::none();
    else if (name == "motion") d->motion = false;
    else if (name == "illumination") d->illumination = false;
    else if (name == "stain") d->stain = false;
    else if (name == "white_balance") d->white_balance = false;
    else if (name == "vignetting") d->vignetting = false;
    else if (name == "noise") d->noise = false;
    else if (name == "defocus") d->defocus = false;
    else if (name == "defects") d->defects = false;
    else if (name == "distortion") d->distortion = false;
    else
      return invalid_argument("--disable: unknown disturbance '" + name +
                              "' (known: all, motion, illumination, stain, white_balance, vignetting, noise, "
                              "defocus, defects, distortion)");
  }
  return Status::ok();
}

namespace {

Status cancelled(const fs::path& output) {
  return Status(ErrorCode::kCancelled, "interrupted; nothing was written to " + output.string());
}

// The station, in virtual time: the pedal is pressed every interval, each
// press steps the microtome and captures one section.
sim::SimStationConfig station_config(const SimulateOptions& o) {
  sim::SimStationConfig config;
  config.species = o.species;
  config.seed = o.seed;
  config.width = o.width;
  config.height = o.height;
  config.disturbances = o.disturbances;
  config.pedal = sim::PedalScript::regular(o.sections, std::chrono::milliseconds(o.press_interval_ms),
                                           sim::stream_seed(o.seed, 0x504544414Cull));
  return config;
}

// manifest.json less its sections and the pedal's counts: the specimen, the
// camera, the disturbances and the conventions the truth is written in.
ordered_json manifest_head(const SimulateOptions& o, sim::SimStation& station, const hal::CameraSettings& settings) {
  ordered_json manifest;
  manifest["format"] = "wood3d-simulated-session";
  manifest["version"] = 1;
  manifest["specimen"] = {{"species", sim::species_name(o.species)},
                          {"seed", o.seed},
                          {"description", station.specimen().describe()}};
  if (auto phi = station.specimen().exact_solid_fraction()) manifest["specimen"]["solid_fraction"] = *phi;
  manifest["pixel_size_um"] = sim::kPixelSizeUm;
  manifest["section_thickness_um"] = sim::kSectionThicknessUm;
  manifest["camera"] = {{"name", station.camera().name()}, {"settings", acquisition::camera_settings_json(settings)}};
  manifest["disturbances"] = disturbances_json(o.disturbances);
  manifest["conventions"] = {
      {"pixels", "x right, y down, pixel centres at integer coordinates"},
      {"specimen_to_image", "maps specimen coordinates in um (x radial, y tangential) to pixels of this image"},
      {"image_to_reference",
       "maps pixels of this image to pixels of section 0: exact without distortion; with it, the affine part "
       "(the slides' poses), and the whole map is through conditions.distortion (docs/simulator.md)"},
      {"distortion",
       "the section as mounted -> the block face: image pixel p shows block point q + u(q), q = "
       "specimen_to_image^-1 (p), u the sum of the compression, waves, wrinkles and stretches listed (sim/distortion.h)"},
      {"labels", "255 = cell wall, 0 = lumen"}};
  return manifest;
}

// Section k's image and truth files, and its manifest entry.
Result<ordered_json> write_section(const fs::path& dir, int k, const acquisition::CycleOutcome& outcome,
                                   const sim::FrameTruth& truth, const Affine2& reference_to_image) {
  const std::string name = section_name(k);
  WOOD3D_RETURN_IF_ERROR(pipeline::write_png(dir / (name + ".png"), outcome.frame.rgb));
  WOOD3D_RETURN_IF_ERROR(pipeline::write_png(dir / "truth" / (name + "_labels.png"), truth.labels));
  ordered_json entry;
  entry["index"] = k;
  entry["file"] = name + ".png";
  entry["labels"] = "truth/" + name + "_labels.png";
  if (any_set(truth.defect_mask)) {
    WOOD3D_RETURN_IF_ERROR(pipeline::write_png(dir / "truth" / (name + "_defects.png"), truth.defect_mask));
    entry["defect_mask"] = "truth/" + name + "_defects.png";
  } else {
    entry["defect_mask"] = nullptr;
  }
  entry["specimen_to_image"] = affine_json(truth.specimen_to_image);
  entry["image_to_reference"] = affine_json(reference_to_image * truth.specimen_to_image.inverse());
  entry["conditions"] = conditions_json(truth.conditions);
  entry["frame"] = {{"sequence", outcome.frame.metadata.sequence},
                    {"timestamp_ns", outcome.frame.metadata.timestamp.count()},
                    {"capture_attempts", outcome.attempts}};
  entry["pedal_press_ns"] = outcome.press.timestamp.count();
  entry["step_pulse_ns"] = outcome.step_at.count();
  entry["step_complete_ns"] = outcome.step_done_at.count();
  return entry;
}

}  // namespace

Status run_simulate(const SimulateOptions& o) {
  WOOD3D_RETURN_IF_ERROR(validate(o));
  Result<StagedDirectory> staged = StagedDirectory::create(o.output, o.force);
  if (!staged.is_ok()) return staged.status().with_context("--output");
  const fs::path dir = staged->path();
  std::error_code ec;
  if (!fs::create_directory(dir / "truth", ec)) return errno_status("create directory", dir / "truth", ec.value());
  InterruptGuard interrupts;

  sim::VirtualClock clock;
  sim::SimStation station(station_config(o), clock);
  acquisition::PressDetector presses(station.pedal(), clock);
  acquisition::CaptureCycle cycle(presses, station.microtome(), station.camera(), clock, &station.step_sensor());
  hal::CameraSettings settings;  // Table I
  settings.width = o.width;
  settings.height = o.height;
  WOOD3D_RETURN_IF_ERROR(station.camera().configure(settings));
  WOOD3D_RETURN_IF_ERROR(station.camera().start());

  ordered_json manifest = manifest_head(o, station, settings);
  ordered_json sections = ordered_json::array();
  Affine2 reference_to_image;
  const hal::Nanos press_wait = std::chrono::milliseconds(o.press_interval_ms) * 2 + std::chrono::seconds(1);
  for (int k = 0; k < o.sections; ++k) {
    if (interrupts.interrupted()) return cancelled(o.output);
    Result<acquisition::CycleOutcome> outcome = cycle.run_once(press_wait);
    if (!outcome.is_ok()) return outcome.status().with_context("section " + std::to_string(k));
    const sim::FrameTruth& truth = *station.camera().last_truth();
    if (!truth.tissue) return internal_error("section " + std::to_string(k) + ": the camera saw an empty slide");
    if (k == 0) reference_to_image = truth.specimen_to_image;
    Result<ordered_json> entry = write_section(dir, k, *outcome, truth, reference_to_image);
    if (!entry.is_ok()) return entry.status();
    sections.push_back(std::move(*entry));
    if (o.progress) std::fprintf(stderr, "\rsimulate: %d/%d sections", k + 1, o.sections);
  }
  if (o.progress) std::fprintf(stderr, "\n");
  manifest["pedal"] = {{"presses_detected", presses.presses()}, {"bounce_edges_discarded", presses.discarded_edges()},
                       {"microtome_pulses", station.microtome().pulse_count()}};
  manifest["sections"] = std::move(sections);
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(dir / "manifest.json", manifest.dump(2) + "\n"));
  if (interrupts.interrupted()) return cancelled(o.output);
  return staged->commit();
}

Result<SimulateOptions> simulate_options(const SimulateArgs& a) {
  SimulateOptions o = a.options;
  WOOD3D_RETURN_IF_ERROR(parse_into(sim::parse_species(a.specimen), "--specimen", o.species));
  WOOD3D_RETURN_IF_ERROR(disable_disturbances(a.clean ? "all," + a.disable : a.disable, &o.disturbances));
  return o;
}

Command add_simulate(CLI::App& app) {
  auto a = std::make_shared<SimulateArgs>();
  SimulateOptions& o = a->options;
  CLI::App* c = app.add_subcommand("simulate", "Run the simulated station and write a session with ground truth");
  c->add_option("--specimen", a->specimen, "spruce | walnut | honeycomb")->required();
  c->add_option("--sections", o.sections, "Number of sections (pedal presses)")->required();
  c->add_option("--seed", o.seed, "Seed: the same seed gives byte-identical files")->default_val(1);
  c->add_option("--output", o.output, "Output directory (created; must not exist unless --force)")->required();
  c->add_flag("--force", o.force, "Replace an existing output directory");
  c->add_option("--width", o.width, "Image width in pixels")->default_val(1280);
  c->add_option("--height", o.height, "Image height in pixels")->default_val(1024);
  c->add_option("--disable", a->disable,
                "Comma-separated disturbances to switch off: all, motion, illumination, stain, "
                "white_balance, vignetting, noise, defocus, defects, distortion");
  c->add_flag("--clean", a->clean, "Switch every disturbance off (same as --disable all)");
  c->add_option("--press-interval-ms", o.press_interval_ms, "Virtual time between pedal presses")->default_val(2000);
  return {c, [a] {
            Result<SimulateOptions> options = simulate_options(*a);
            if (!options.is_ok()) return options.status();
            options->progress = ::isatty(STDERR_FILENO) != 0;
            WOOD3D_RETURN_IF_ERROR(run_simulate(*options));
            std::printf("wrote %d sections of %s to %s\n", options->sections, a->specimen.c_str(), options->output.c_str());
            return Status::ok();
          }};
}

}  // namespace wood3d::cli
