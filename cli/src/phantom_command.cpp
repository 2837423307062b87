// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/phantom_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "command_line.h"

#include "wood3d/base/text.h"
#include "wood3d/pipeline/volume.h"
#include "wood3d/sim/truth_volume.h"

namespace wood3d::cli {

namespace fs = std::filesystem;

namespace {

template <typename T>
Result<std::array<T, 3>> parse_triple(const std::string& text, const char* what) {
  const std::optional<std::vector<double>> v = parse_number_list(text, 3);
  if (!v) return invalid_argument(std::string(what) + " '" + text + "': expected three comma-separated numbers");
  std::array<T, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!((*v)[i] > 0)) return invalid_argument(std::string(what) + " '" + text + "': every value must be positive");
    out[i] = static_cast<T>((*v)[i]);
    if (static_cast<double>(out[i]) != (*v)[i]) return invalid_argument(std::string(what) + " '" + text + "': expected whole numbers");
  }
  return out;
}

}  // namespace

Status run_phantom(const PhantomOptions& o) {
  auto species = sim::parse_species(o.specimen);
  if (!species.is_ok()) return species.status().with_context("--specimen");
  auto size = parse_triple<int>(o.size, "--size");
  if (!size.is_ok()) return size.status();
  auto voxel = parse_triple<double>(o.voxel, "--voxel");
  if (!voxel.is_ok()) return voxel.status();
  const auto [nx, ny, nz] = *size;
  if (static_cast<double>(nx) * ny * nz > 4e9) return invalid_argument("--size " + o.size + ": more than 4 billion voxels");
  if (fs::exists(o.output) && !o.force) return failed_precondition(o.output.string() + " exists: use --force to replace it");
  const auto specimen = sim::make_specimen(*species, o.seed);
  sim::TruthGrid grid = sim::centred_grid(nx, ny, nz, (*voxel)[0], (*voxel)[1], (*voxel)[2]);
  grid.origin_x_um += o.offset_x_um;
  grid.origin_y_um += o.offset_y_um;
  const std::vector<std::uint8_t> labels = sim::sample_labels(*specimen, grid);
  pipeline::Volume volume(nx, ny, pipeline::Spacing{(*voxel)[0], (*voxel)[1], (*voxel)[2]});
  const auto slice = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
  for (int z = 0; z < nz; ++z) {
    cv::Mat m(ny, nx, CV_8UC1, const_cast<std::uint8_t*>(labels.data() + static_cast<std::size_t>(z) * slice));
    if (Status s = volume.append(m); !s) return s;
  }
  pipeline::NrrdProvenance p;
  p.fields.emplace_back("phantom", specimen->describe());
  p.fields.emplace_back("seed", std::to_string(o.seed));
  p.fields.emplace_back("window_origin_um", std::to_string(grid.origin_x_um) + "," + std::to_string(grid.origin_y_um));
  if (auto phi = specimen->exact_solid_fraction()) p.fields.emplace_back("exact_solid_fraction", std::to_string(*phi));
  return pipeline::write_nrrd(o.output, volume, p);
}


Command add_phantom(CLI::App& app) {
  auto o = std::make_shared<PhantomOptions>();
  CLI::App* c = app.add_subcommand("phantom", "Write a simulated specimen's exact label volume as NRRD");
  c->add_option("--specimen", o->specimen, "spruce | walnut | honeycomb")->capture_default_str();
  c->add_option("--seed", o->seed, "Seed of the specimen")->capture_default_str();
  c->add_option("--size", o->size, "nx,ny,nz voxels")->capture_default_str();
  c->add_option("--voxel", o->voxel, "Voxel size x,y,z in um")->capture_default_str();
  c->add_option("--offset-x", o->offset_x_um, "Shift of the window along x, um")->capture_default_str();
  c->add_option("--offset-y", o->offset_y_um, "Shift of the window along y, um")->capture_default_str();
  c->add_option("--output", o->output, "NRRD file")->required();
  c->add_flag("--force", o->force, "Replace an existing file");
  return {c, [o] {
            WOOD3D_RETURN_IF_ERROR(run_phantom(*o));
            std::printf("wrote %s (%s)\n", o->output.c_str(), o->specimen.c_str());
            return Status::ok();
          }};
}

}  // namespace wood3d::cli
