// SPDX-License-Identifier: AGPL-3.0-or-later
// `wood3d anatomy` on inputs whose answers are known (a drawn lattice as a
// process output's masks and as a label NRRD), and on bad input: each refused
// with an error naming the file, key or value, and nothing written.

#include "wood3d/cli/anatomy_command.h"

#include "anatomy_plots.h"  // cli/src

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "wood3d/base/file_util.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

constexpr int kCells = 8, kPitch = 40, kWall = 7;  // px; the lattice is kCells * kPitch + kWall square
constexpr double kUm = 0.5;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("wood3d-anat-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

// A lattice of square lumens (kPitch - kWall) in walls kWall thick, in a
// frame of void (0) `margin` px wide, as a registered section lies in its mask
// (250 px: 0.14 mm² of void, more than the largest lumen, 0.1 mm²).
cv::Mat lattice(int margin) {
  const int side = kCells * kPitch + kWall;
  cv::Mat m = cv::Mat::zeros(side + 2 * margin, side + 2 * margin, CV_8U);
  m(cv::Rect(margin, margin, side, side)).setTo(255);
  for (int j = 0; j < kCells; ++j)
    for (int i = 0; i < kCells; ++i)
      m(cv::Rect(margin + i * kPitch + kWall, margin + j * kPitch + kWall, kPitch - kWall, kPitch - kWall)).setTo(0);
  return m;
}

ImageU8 image_of(const cv::Mat& m) {
  ImageU8 img(m.cols, m.rows, 1);
  for (int y = 0; y < m.rows; ++y) std::copy(m.ptr(y), m.ptr(y) + m.cols, img.row(y));
  return img;
}

// A process output: masks/NNNN.png, the lattice or `masks[k]` as section k
// (NNNN = indices[k]), and a report.json with the pixel size.
fs::path process_output(const std::string& name, const std::vector<int>& indices, const std::string& report,
                        const std::vector<cv::Mat>& masks = {}) {
  const fs::path dir = scratch(name);
  fs::create_directories(dir / "masks");
  for (std::size_t k = 0; k < indices.size(); ++k) {
    char file[32];
    std::snprintf(file, sizeof file, "%04d.png", indices[k]);
    EXPECT_TRUE(pipeline::write_png(dir / "masks" / file, image_of(k < masks.size() ? masks[k] : lattice(250))).is_ok());
  }
  EXPECT_TRUE(write_file_atomically(dir / "report.json", report).is_ok());
  return dir;
}

const std::string kReport = R"({"config": {"pixel_spacing_um": {"x": 0.5, "y": 0.5, "z": 15}}})";

// What is drawn in panel (col, row) of a plot of 480 x 240 px panels (the
// frame's inside: 44 px in from the panel's left, 28 from its top, 424 x 188):
// the pixels of colour (lines and bars; the ground is white, frames and text
// grey), and the first and last of their columns and rows as fractions of the
// frame, left to right and top to bottom; only the columns from x_from to
// x_to (fractions) are looked at.
struct Ink {
  int pixels = 0;
  double x_first = 1, x_last = 0, y_first = 1, y_last = 0;
};

Ink ink(const ImageU8& img, int col, int row, double x_from = 0, double x_to = 1) {
  const int x0 = col * 480 + 44, y0 = row * 240 + 28, w = 424, h = 188;
  Ink out;
  for (int y = y0 + 1; y < y0 + h - 1; ++y)
    for (int x = std::max(x0 + 1, x0 + int(x_from * w)); x < std::min(x0 + w - 1, x0 + int(x_to * w)); ++x) {
      const std::uint8_t* p = img.row(y) + 3 * x;
      if (std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) <= 40) continue;
      ++out.pixels;
      const double fx = double(x - x0) / w, fy = double(y - y0) / h;
      out.x_first = std::min(out.x_first, fx), out.x_last = std::max(out.x_last, fx);
      out.y_first = std::min(out.y_first, fy), out.y_last = std::max(out.y_last, fy);
    }
  return out;
}

ImageU8 read_plot(const fs::path& png) {
  Result<ImageU8> img = pipeline::read_image(png, 3);
  EXPECT_TRUE(img.is_ok()) << png;
  return img.is_ok() ? std::move(*img) : ImageU8();
}

std::vector<std::string> lines(const fs::path& p) {
  std::istringstream in(*read_file(p));
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(AnatomyCommand, ProcessOutputMeasuresTheLatticeIgnoringTheVoid) {
  const fs::path in = process_output("ok", {0, 1, 2}, kReport), out = scratch("ok-out");
  AnatomyOptions o;
  o.input = in, o.output = out;
  AnatomySummary done;
  const Status s = run_anatomy(o, &done);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(done.sections, 3);
  const double side = kCells * kPitch + kWall, lumen = kPitch - kWall;
  EXPECT_DOUBLE_EQ(done.porosity_mean, kCells * kCells * lumen * lumen / (side * side));
  const std::vector<std::string> csv = lines(out / "sections.csv");
  ASSERT_EQ(csv.size(), 4u);
  EXPECT_EQ(csv[0].rfind("section,source,covered_mm2,porosity,lumens_complete", 0), 0u) << csv[0];
  const json j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["input"]["kind"], "process output");
  EXPECT_DOUBLE_EQ(j["pixel_um"].get<double>(), kUm);
  EXPECT_EQ(j["mean_over_sections"]["lumens_complete"]["mean"].get<double>(), kCells * kCells);
  EXPECT_DOUBLE_EQ(j["mean_over_sections"]["dwt_rad_um"]["mean"].get<double>(), kWall * kUm);
  EXPECT_DOUBLE_EQ(j["mean_over_sections"]["dwt_tan_um"]["mean"].get<double>(), kWall * kUm);
  EXPECT_DOUBLE_EQ(j["mean_over_sections"]["drad_um"]["mean"].get<double>(), lumen * kUm);
  EXPECT_EQ(j["mean_over_sections"]["dwt_rad_um"]["unit"], "um");
  EXPECT_DOUBLE_EQ(j["mean_over_sections"]["lumen_area_median_um2"]["mean"].get<double>(), lumen * lumen * kUm * kUm);
  // The 3D measures, binned 2 x 2: walls of 7 px become 4 voxels (a 1 + 1
  // block is wall), lumens 33 px 16 voxels of 1 um, in a 163-voxel lattice.
  const json& v = j["volume"];
  EXPECT_EQ(v["voxels"]["bin"], 2);
  EXPECT_DOUBLE_EQ(v["porosity"].get<double>(), kCells * kCells * 16.0 * 16.0 / (163.0 * 163.0));
  EXPECT_EQ(v["euler_characteristic"]["wall_26"], 1 - kCells * kCells);
  EXPECT_EQ(v["euler_characteristic"]["lumen_6"], kCells * kCells);
  EXPECT_NEAR(v["local_thickness_um"]["median"].get<double>(), 3.0, 1.0 / 32);  // 4 voxels (even): 3
  // Lumens straight through the stack: intercepts unbounded along z, but the
  // slanted lattice directions (1 voxel across, 15 um along z) cross walls.
  EXPECT_GT(v["anisotropy"]["degree"].get<double>(), 0.95);
  EXPECT_NEAR(v["anisotropy"]["main_direction"][2].get<double>(), 1.0, 1e-6);
  // Three sections: boxes of 2 only fit under the smallest extent, no slope.
  EXPECT_TRUE(v["box_counting"]["dimension"].is_null());
  EXPECT_EQ(v["box_counting"]["fit_max"], 2);
  // The lumens followed through the stack: the 64 cells, straight, the void left out.
  const std::vector<std::string> lumens = lines(out / "lumens.csv");
  ASSERT_EQ(lumens.size(), 1u + kCells * kCells);
  EXPECT_EQ(lumens[0], "id,z_first,z_last,sections,starts_inside,ends_inside,cut,area_mean_um2,area_min_um2,area_max_um2,"
                       "diameter_first_um,diameter_last_um,path_um,straight_um,tortuosity,taper_um_per_mm");
  EXPECT_NE(lumens[1].find(",0,2,3,0,0,0,272.25,272.25,272.25,"), std::string::npos) << lumens[1];
  EXPECT_NE(lumens[1].find(",30,30,1,0"), std::string::npos) << lumens[1];
  EXPECT_EQ(j["lumens"]["tracked"], kCells * kCells);
  EXPECT_EQ(j["lumens"]["through_the_stack"], kCells * kCells);
  EXPECT_EQ(j["lumens"]["start_inside"], 0);
  for (const char* png : {"sections.png", "thickness_3d.png", "lumens.png"}) {
    const Result<ImageU8> img = pipeline::read_image(out / png, 3);
    ASSERT_TRUE(img.is_ok()) << png;
    EXPECT_EQ(img->width, 960) << png;
  }
  // lumens.png: every lumen the same through the 3 sections.
  const ImageU8 plot = read_plot(out / "lumens.png");
  ASSERT_EQ(plot.height, 720);
  const Ink area = ink(plot, 0, 0), drift = ink(plot, 1, 0), length = ink(plot, 0, 1), tortuosity = ink(plot, 1, 1),
            taper = ink(plot, 0, 2);
  EXPECT_GT(area.pixels, 400);  // flat lines 272.25 um2 across the middle, over the whole depth
  EXPECT_LT(area.x_first, 0.01);
  EXPECT_GT(area.x_last, 0.99);
  EXPECT_GT(area.y_first, 0.45);
  EXPECT_LT(area.y_last, 0.55);
  EXPECT_GT(drift.pixels, 400);  // no drift: along the bottom
  EXPECT_GT(drift.y_first, 0.97);
  // One bar, 3 sections of 3 (30 .. 45 um of 45), full height.
  EXPECT_GT(length.pixels, 20000);
  EXPECT_NEAR(length.x_first, 2.0 / 3, 0.01);
  EXPECT_LT(length.y_first, 0.01);
  // Tortuosity 1 and taper 0 for all: one bar in the middle of the range
  // around the value (bar 4 of 8, sqrt(64)).
  for (const Ink& one : {tortuosity, taper}) {
    EXPECT_GT(one.pixels, 8000);
    EXPECT_NEAR(one.x_first, 0.5, 0.01);
    EXPECT_NEAR(one.x_last, 0.625, 0.01);
    EXPECT_LT(one.y_first, 0.01);
  }
  EXPECT_EQ(ink(plot, 1, 2).pixels, 0);  // the caption: text
  EXPECT_TRUE(j["files"].contains("lumens.png"));
  // An existing output is kept unless forced.
  EXPECT_FALSE(run_anatomy(o).is_ok());
  o.force = true;
  EXPECT_TRUE(run_anatomy(o).is_ok());
  fs::remove_all(in), fs::remove_all(out);
}

// A lumen that starts inside the stack (wall-plugged in the first section)
// and one that ends inside (plugged in the last).
TEST(AnatomyCommand, TheLumensPlotShowsLumensThatStartAndEndInside) {
  std::vector<cv::Mat> masks(4, lattice(250));
  for (cv::Mat& m : masks) m = m.clone();
  masks[0](cv::Rect(250 + kWall, 250 + kWall, kPitch - kWall, kPitch - kWall)).setTo(255);
  masks[3](cv::Rect(250 + kPitch + kWall, 250 + kPitch + kWall, kPitch - kWall, kPitch - kWall)).setTo(255);
  const fs::path in = process_output("ends", {0, 1, 2, 3}, kReport, masks), out = scratch("ends-out");
  AnatomyOptions o;
  o.input = in, o.output = out;
  const Status s = run_anatomy(o);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  const json j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["lumens"]["tracked"], kCells * kCells);
  EXPECT_EQ(j["lumens"]["start_inside"], 1);
  EXPECT_EQ(j["lumens"]["end_inside"], 1);
  EXPECT_EQ(j["lumens"]["through_the_stack"], kCells * kCells - 2);
  // Lengths: 62 lumens in 4 sections (the last bar, 45 .. 60 um), 2 in 3
  // (30 .. 45 um: 2/62 of the height).
  const ImageU8 plot = read_plot(out / "lumens.png");
  ASSERT_EQ(plot.width, 960);
  ASSERT_EQ(plot.height, 720);
  const Ink length = ink(plot, 0, 1);
  EXPECT_NEAR(length.x_first, 0.5, 0.01);
  EXPECT_GT(length.x_last, 0.98);
  EXPECT_LT(length.y_first, 0.01);
  const Ink three = ink(plot, 0, 1, 0.5, 0.75), four = ink(plot, 0, 1, 0.75, 1);
  EXPECT_GT(three.pixels, 500);
  EXPECT_NEAR(three.y_first, 1 - 2.0 / 62, 0.01);
  EXPECT_LT(four.y_first, 0.01);
  EXPECT_GT(ink(plot, 0, 0).pixels, 400);
  fs::remove_all(in), fs::remove_all(out);
}

// One section: nothing to follow through the stack; the command succeeds and
// lumens.png says so in the panels of profiles, tortuosity and taper.
TEST(AnatomyCommand, OneSectionWritesTheLumensPlotWithoutProfiles) {
  const fs::path in = process_output("one", {0}, kReport), out = scratch("one-out");
  AnatomyOptions o;
  o.input = in, o.output = out;
  const Status s = run_anatomy(o);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  const json j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["lumens"]["tracked"], kCells * kCells);
  EXPECT_TRUE(j["lumens"]["median_tortuosity"].is_null());
  const ImageU8 plot = read_plot(out / "lumens.png");
  ASSERT_EQ(plot.width, 960);
  ASSERT_EQ(plot.height, 720);
  for (const auto& [col, row] : std::vector<std::pair<int, int>>{{0, 0}, {1, 0}, {1, 1}, {0, 2}, {1, 2}})
    EXPECT_EQ(ink(plot, col, row).pixels, 0) << col << "," << row;
  const Ink length = ink(plot, 0, 1);  // one bar, 1 section of 1, the whole frame
  EXPECT_GT(length.pixels, 70000);
  EXPECT_LT(length.x_first, 0.01);
  EXPECT_GT(length.x_last, 0.98);
  fs::remove_all(in), fs::remove_all(out);
}

// The plot on its own: no lumen at all, and NaN among the values.
TEST(AnatomyPlots, LumensPlotWithoutLumensAndWithNaN) {
  const fs::path dir = scratch("plots");
  fs::create_directories(dir);
  LumenStats none;
  none.sections = 3, none.z_um = 15;
  ASSERT_TRUE(write_lumens_plot(dir / "none.png", none).is_ok());
  const ImageU8 empty = read_plot(dir / "none.png");
  ASSERT_EQ(empty.height, 720);
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 2; ++col) EXPECT_EQ(ink(empty, col, row).pixels, 0) << col << "," << row;

  const double nan = std::numeric_limits<double>::quiet_NaN();
  LumenStats s;
  s.sections = 5, s.z_um = 10, s.tracked = 3;
  s.sections_seen = {5, 5, 2};
  s.tortuosity = {1.0, nan, 1.02, 1.01};
  s.taper_um_per_mm = {nan, nan};
  s.longest = {{120, {0, 10, 20, 30, 40}, {110, nan, 120, 130, 100}, {0, 1, nan, 2, 2}}};
  ASSERT_TRUE(write_lumens_plot(dir / "nan.png", s).is_ok());
  const ImageU8 plot = read_plot(dir / "nan.png");
  const Ink area = ink(plot, 0, 0);  // a dot at 0 um, a line from 20 to 40 um
  EXPECT_GT(area.pixels, 100);
  EXPECT_LT(area.x_first, 0.02);
  EXPECT_GT(area.x_last, 0.98);
  EXPECT_GT(ink(plot, 1, 0).pixels, 50);
  EXPECT_GT(ink(plot, 1, 1).pixels, 1000);  // 3 finite values of 4
  EXPECT_EQ(ink(plot, 0, 2).pixels, 0);     // no finite taper: "no uncut lumen seen in two sections"
  fs::remove_all(dir);
}

TEST(AnatomyCommand, LabelVolumeWithRoi) {
  const fs::path dir = scratch("nrrd");
  fs::create_directories(dir);
  const cv::Mat m = lattice(0);
  pipeline::Volume v(m.cols, m.rows, {kUm, kUm, 15});
  ASSERT_TRUE(v.append(m).is_ok());
  ASSERT_TRUE(v.append(m).is_ok());
  ASSERT_TRUE(pipeline::write_nrrd(dir / "v.nrrd", v).is_ok());
  AnatomyOptions o;
  o.input = dir / "v.nrrd", o.output = dir / "out";
  o.roi = "0,0," + std::to_string(3 * kPitch + kWall) + "," + std::to_string(2 * kPitch + kWall);  // 3 x 2 cells
  o.radial_axis = "y";
  ASSERT_TRUE(run_anatomy(o).is_ok());
  const json j = json::parse(*read_file(dir / "out" / "anatomy.json"));
  EXPECT_EQ(j["input"]["kind"], "label volume");
  EXPECT_EQ(j["radial_axis"]["used"], "y");
  EXPECT_EQ(j["mean_over_sections"]["lumens_complete"]["mean"].get<double>(), 6);
  EXPECT_EQ(lines(dir / "out" / "sections.csv").size(), 3u);
  fs::remove_all(dir);
}

// Runs the command expecting a refusal whose message contains `names`, and
// that nothing was written.
void expect_refused(AnatomyOptions o, const std::string& names) {
  o.output = scratch("refused-out");
  const Status s = run_anatomy(o);
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find(names), std::string::npos) << s.to_string();
  EXPECT_FALSE(fs::exists(o.output)) << "something was written for: " << s.to_string();
  for (const auto& e : fs::directory_iterator(o.output.parent_path()))
    EXPECT_EQ(e.path().filename().string().find("refused-out"), std::string::npos) << e.path();
}

// A daemon session's pipeline/: masks and volume.nrrd, no report.json; the
// volume gives the pixel size and the section spacing.
TEST(AnatomyCommand, ADaemonSessionsPipelineFolderTakesItsSpacingFromTheVolume) {
  const fs::path in = process_output("daemon", {0, 1, 2}, kReport), out = scratch("daemon-out");
  fs::remove(in / "report.json");
  const cv::Mat m = lattice(250);
  pipeline::Volume v(m.cols, m.rows, {kUm, kUm, 15});
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(v.append(m).is_ok());
  ASSERT_TRUE(pipeline::write_nrrd(in / "volume.nrrd", v).is_ok());
  AnatomyOptions o;
  o.input = in, o.output = out;
  const Status s = run_anatomy(o);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  const json j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["input"]["kind"], "daemon pipeline");
  EXPECT_DOUBLE_EQ(j["pixel_um"].get<double>(), kUm);
  EXPECT_EQ(j["mean_over_sections"]["lumens_complete"]["mean"].get<double>(), kCells * kCells);
  EXPECT_DOUBLE_EQ(j["volume"]["voxels"]["spacing_um"][2].get<double>(), 15.0);
  EXPECT_EQ(lines(out / "lumens.csv").size(), 1u + kCells * kCells);
  // Neither report.json nor a volume: the pixel size is missing, by name.
  fs::remove(in / "volume.nrrd");
  expect_refused(o, "report.json (needed for the pixel size)");
  fs::remove_all(in), fs::remove_all(out);
}

// A daemon session's pipeline/ with cuts not imaged: masks/NNNN.png (the
// lattice, or `masks[k]`, as mask indices[k]) with their coverage (the
// lattice's frame), and a volume.nrrd `depth` slices deep whose header names
// `declared` in cut_not_imaged, as wood3dd writes it.
fs::path pipeline_folder(const std::string& name, const std::vector<int>& indices, const std::string& declared, int depth,
                         const std::vector<cv::Mat>& masks = {}) {
  const fs::path dir = process_output(name, indices, kReport, masks);
  fs::remove(dir / "report.json");
  fs::create_directories(dir / "coverage");
  cv::Mat cover = cv::Mat::zeros(lattice(250).size(), CV_8U);
  cover(cv::Rect(250, 250, kCells * kPitch + kWall, kCells * kPitch + kWall)).setTo(255);
  for (int i : indices) {
    char file[32];
    std::snprintf(file, sizeof file, "%04d.png", i);
    EXPECT_TRUE(pipeline::write_png(dir / "coverage" / file, image_of(cover)).is_ok());
  }
  pipeline::Volume v(cover.cols, cover.rows, {kUm, kUm, 15});
  for (int k = 0; k < depth; ++k) EXPECT_TRUE(v.append(cover).is_ok());  // the header is what is read
  pipeline::NrrdProvenance p;
  p.fields = {{"software", "wood3dd"}, {"session", name}};
  if (!declared.empty()) p.fields.emplace_back("cut_not_imaged", declared + " (each repeats the slice before it; none before the first image)");
  EXPECT_TRUE(pipeline::write_nrrd(dir / "volume.nrrd", v, p).is_ok());
  return dir;
}

// Section 3 cut but not imaged, section 2 with its first lumen plugged by
// wall: section 3 is a row without measures, and the 3D volume (6 slices,
// binned 2: 163 x 163 voxels of sample each, 10185 of them wall, a lumen
// 16 x 16) and the lumen paths repeat section 2 for it.
TEST(AnatomyCommand, ADaemonPipelinesCutsNotImagedAreRowsWithoutMeasuresAndRepeatTheSliceBefore) {
  std::vector<cv::Mat> masks(5, lattice(250));
  masks[2] = masks[2].clone();
  masks[2](cv::Rect(250 + kWall, 250 + kWall, kPitch - kWall, kPitch - kWall)).setTo(255);
  const fs::path in = pipeline_folder("gap", {0, 1, 2, 4, 5}, "0003", 6, masks), out = scratch("gap-out");
  AnatomyOptions o;
  o.input = in, o.output = out;
  AnatomySummary done;
  const Status s = run_anatomy(o, &done);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(done.sections, 6);
  EXPECT_EQ(done.sections_not_imaged, 1);
  const std::vector<std::string> csv = lines(out / "sections.csv");
  ASSERT_EQ(csv.size(), 7u);
  EXPECT_EQ(csv[3].rfind("2,0002.png,", 0), 0u) << csv[3];
  EXPECT_EQ(csv[4], "3,0003 (not imaged)" + std::string(29, ',') + ",") << "29 measures and ms, all empty";
  EXPECT_EQ(std::count(csv[0].begin(), csv[0].end(), ','), std::count(csv[4].begin(), csv[4].end(), ',')) << csv[0];
  EXPECT_EQ(csv[5].rfind("4,0004.png,", 0), 0u) << csv[5];
  const json j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["input"]["kind"], "daemon pipeline");
  EXPECT_EQ(j["input"]["sections"], 6);
  EXPECT_EQ(j["input"]["not_imaged"], json::array({"0003"}));
  EXPECT_EQ(j["sections_measured"], 5);
  EXPECT_EQ(j["sections_void"], 0);
  EXPECT_EQ(j["sections_not_imaged"], 1);
  EXPECT_EQ(j["mean_over_sections"]["lumens_complete"]["sections"], 5);
  EXPECT_DOUBLE_EQ(j["mean_over_sections"]["lumens_complete"]["mean"].get<double>(), (4 * 64 + 63) / 5.0);
  const json& v = j["volume"];
  EXPECT_EQ(v["voxels"]["size"][2], 6);
  EXPECT_DOUBLE_EQ(v["voxels"]["spacing_um"][2].get<double>(), 15.0);
  EXPECT_EQ(v["wall_voxels"], 6 * 10185 + 2 * 256) << "the plugged lumen in section 2 and its repeat";
  EXPECT_EQ(v["lumen_voxels"], 6 * 64 * 256 - 2 * 256);
  // 63 lumens followed through all 6 sections (the repeat a sighting).
  const std::vector<std::string> lumens = lines(out / "lumens.csv");
  const auto through = std::count_if(lumens.begin(), lumens.end(),
                                     [](const std::string& l) { return l.find(",0,5,6,0,0,0,272.25,") != std::string::npos; });
  EXPECT_EQ(through, 63);
  fs::remove_all(in), fs::remove_all(out);
}

// Cuts before the first image are declared too ("none before the first
// image"): the stack starts at the first mask, 0002.
TEST(AnatomyCommand, ADaemonPipelineStartsAtItsFirstMaskAfterCutsNotImaged) {
  const fs::path in = pipeline_folder("late", {2, 3, 4}, "0000 0001", 3), out = scratch("late-out");
  AnatomyOptions o;
  o.input = in, o.output = out;
  const Status s = run_anatomy(o);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  const std::vector<std::string> csv = lines(out / "sections.csv");
  ASSERT_EQ(csv.size(), 4u);
  EXPECT_EQ(csv[1].rfind("0,0002.png,", 0), 0u) << csv[1];
  EXPECT_EQ(csv[3].rfind("2,0004.png,", 0), 0u) << csv[3];
  const json j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["input"]["not_imaged"], json::array({"0000", "0001"}));
  EXPECT_EQ(j["sections_measured"], 3);
  EXPECT_EQ(j["sections_not_imaged"], 0);
  EXPECT_EQ(j["volume"]["voxels"]["size"][2], 3);
  EXPECT_EQ(j["lumens"]["through_the_stack"], kCells * kCells);
  fs::remove_all(in), fs::remove_all(out);
}

// Only the holes volume.nrrd declares are accepted, and the volume must be
// as deep as the stack they make.
TEST(AnatomyCommand, AHoleThePipelineDoesNotDeclareIsRefused) {
  AnatomyOptions o;
  o.input = pipeline_folder("gap-bad", {0, 1, 2, 4, 6}, "0003", 7);
  expect_refused(o, (o.input / "masks" / "0005.png").string() +
                        " is missing: the masks are numbered 0000 to 0006 with holes (5 files); " +
                        (o.input / "volume.nrrd").string() + " declares only 0003 not imaged");
  fs::remove_all(o.input);
  o.input = pipeline_folder("gap-none", {2, 3, 4}, "", 3);
  expect_refused(o, (o.input / "masks" / "0000.png").string() + " is missing: the masks are numbered 0000 to 0004 with holes (3 files)");
  fs::remove_all(o.input);
  o.input = pipeline_folder("gap-there", {0, 1, 2, 4}, "0002 0003", 5);
  expect_refused(o, "volume.nrrd: cut_not_imaged names 0002, but " + (o.input / "masks" / "0002.png").string() + " is there");
  fs::remove_all(o.input);
  o.input = pipeline_folder("gap-after", {0, 1, 2}, "0005", 3);
  expect_refused(o, "cut_not_imaged names 0005, but the last mask is 0002.png");
  fs::remove_all(o.input);
  o.input = pipeline_folder("gap-depth", {0, 1, 2, 4}, "0003", 4);
  expect_refused(o, "volume.nrrd: 4 slices, but the masks 0000.png to 0004.png make a stack of 5");
  fs::remove_all(o.input);
  o.input = pipeline_folder("gap-text", {0, 1, 2, 4}, "0003 three", 5);
  expect_refused(o, "volume.nrrd: comment cut_not_imaged '0003 three (each repeats");
  fs::remove_all(o.input);
}

// A section that fills the frame but for a notch of void at its top-left
// corner, 83 x 83 px (0.0017 mm^2: far under the 0.1 mm^2 the guess needs):
// the 2 x 2 cells there and the wall up to the middle of the walls beyond.
constexpr int kNotch = 2 * kPitch + kWall / 2;
cv::Mat notched_lattice() {
  cv::Mat m = lattice(0);
  m(cv::Rect(0, 0, kNotch, kNotch)).setTo(0);
  return m;
}
cv::Mat notch_coverage() {
  cv::Mat c = lattice(0);
  c.setTo(255);
  c(cv::Rect(0, 0, kNotch, kNotch)).setTo(0);
  return c;
}

// coverage/NNNN.png for sections 0 .. n-1.
void write_coverage(const fs::path& dir, const std::vector<cv::Mat>& coverage) {
  fs::create_directories(dir / "coverage");
  for (std::size_t k = 0; k < coverage.size(); ++k) {
    char file[32];
    std::snprintf(file, sizeof file, "%04zu.png", k);
    EXPECT_TRUE(pipeline::write_png(dir / "coverage" / file, image_of(coverage[k])).is_ok());
  }
}

// Within the pipeline's coverage the notch is void: 60 complete lumens, none
// cut, in the frame less the notch. Without it the notch is guessed to be a
// lumen cut by the image border (the old answer, still that of older outputs).
TEST(AnatomyCommand, ThePipelinesCoverageKeepsASmallVoidAtTheBorderOutOfTheLumens) {
  const fs::path in = process_output("cov", {0, 1, 2}, kReport, std::vector<cv::Mat>(3, notched_lattice()));
  const fs::path out = scratch("cov-out");
  write_coverage(in, std::vector<cv::Mat>(3, notch_coverage()));
  AnatomyOptions o;
  o.input = in, o.output = out;
  const Status s = run_anatomy(o);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  const double side = kCells * kPitch + kWall, lumen = kPitch - kWall, cells = kCells * kCells - 4;
  const double covered = side * side - kNotch * kNotch;  // px
  json j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["input"]["coverage"], "pipeline");
  EXPECT_TRUE(j["options"]["min_void_um2"].is_null());
  const json* m = &j["mean_over_sections"];
  EXPECT_EQ((*m)["lumens_complete"]["mean"].get<double>(), cells);
  EXPECT_EQ((*m)["lumens_cut"]["mean"].get<double>(), 0);
  EXPECT_NEAR((*m)["covered_mm2"]["mean"].get<double>(), covered * kUm * kUm * 1e-6, 1e-9);
  EXPECT_NEAR((*m)["porosity"]["mean"].get<double>(), cells * lumen * lumen / covered, 1e-12);
  EXPECT_NEAR((*m)["cell_density_per_mm2"]["mean"].get<double>(), cells / (covered * kUm * kUm * 1e-6), 1e-6);
  EXPECT_EQ(j["lumens"]["tracked"], cells) << "the void is no lumen along the stack either";
  // A ROI of 4 x 4 cells around the notch: the coverage is cropped with the mask.
  const int roi = 4 * kPitch + kWall;
  o.roi = "0,0," + std::to_string(roi) + "," + std::to_string(roi);
  o.force = true;
  ASSERT_TRUE(run_anatomy(o).is_ok());
  j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["mean_over_sections"]["lumens_complete"]["mean"].get<double>(), 16 - 4);
  EXPECT_NEAR(j["mean_over_sections"]["porosity"]["mean"].get<double>(),
              12 * lumen * lumen / (roi * roi - kNotch * kNotch), 1e-12);
  o.roi.clear();

  fs::remove_all(in / "coverage");
  ASSERT_TRUE(run_anatomy(o).is_ok());
  j = json::parse(*read_file(out / "anatomy.json"));
  EXPECT_EQ(j["input"]["coverage"], "guessed from the masks");
  EXPECT_DOUBLE_EQ(j["options"]["min_void_um2"].get<double>(), 0.1e6);
  m = &j["mean_over_sections"];
  EXPECT_EQ((*m)["lumens_complete"]["mean"].get<double>(), cells);
  EXPECT_EQ((*m)["lumens_cut"]["mean"].get<double>(), 1) << "the notch";
  EXPECT_NEAR((*m)["covered_mm2"]["mean"].get<double>(), side * side * kUm * kUm * 1e-6, 1e-9);
  EXPECT_NEAR((*m)["porosity"]["mean"].get<double>(), (cells * lumen * lumen + kNotch * kNotch) / (side * side), 1e-12);
  EXPECT_NEAR((*m)["cell_density_per_mm2"]["mean"].get<double>(), (cells + 0.5) / (side * side * kUm * kUm * 1e-6), 1e-6);
  fs::remove_all(in), fs::remove_all(out);
}

// With a coverage folder, every mask needs its coverage, of its size.
TEST(AnatomyCommand, AMissingOrMismatchedCoverageIsRefusedNamingTheFile) {
  AnatomyOptions o;
  o.input = process_output("cov-bad", {0, 1, 2}, kReport, std::vector<cv::Mat>(3, notched_lattice()));
  write_coverage(o.input, std::vector<cv::Mat>(3, notch_coverage()));
  fs::remove(o.input / "coverage" / "0001.png");
  expect_refused(o, (o.input / "coverage" / "0001.png").string() +
                        " is missing: with a coverage folder every mask needs its coverage (" +
                        (o.input / "masks" / "0001.png").string() + ")");
  write_coverage(o.input, {notch_coverage(), notch_coverage(), cv::Mat(100, 90, CV_8U, cv::Scalar(255))});
  expect_refused(o, (o.input / "coverage" / "0002.png").string() + ": 90x100, its mask " +
                        (o.input / "masks" / "0002.png").string() + " is 327x327");
  fs::remove_all(o.input);
}

TEST(AnatomyCommand, BadProcessOutputsAreRefusedNamingTheProblem) {
  AnatomyOptions o;
  o.input = process_output("holes", {0, 1, 3}, kReport);
  expect_refused(o, "0002.png is missing: the masks are numbered 0000 to 0003 with holes (3 files)");
  fs::remove_all(o.input);
  o.input = process_output("nomasks", {}, kReport);
  fs::remove_all(o.input / "masks");
  expect_refused(o, "no masks folder");
  fs::remove_all(o.input);
  o.input = process_output("nospacing", {0}, R"({"config": {"bin": 1}})");
  expect_refused(o, "config.pixel_spacing_um.x");
  fs::remove_all(o.input);
  o.input = process_output("noz", {0}, R"({"config": {"pixel_spacing_um": {"x": 0.5, "y": 0.5}}})");
  expect_refused(o, "no section spacing (report.json config.pixel_spacing_um.z)");
  fs::remove_all(o.input);
  o.input = process_output("roi", {0, 1}, kReport);
  o.roi = "700,700,200,200";
  expect_refused(o, "--roi 700,700,200,200: outside the 827x827 section");
  o.roi.clear();
  o.radial_axis = "z";
  expect_refused(o, "radial axis 'z'");
  fs::remove_all(o.input);
  o = AnatomyOptions{};
  o.input = scratch("nothing-here");
  expect_refused(o, "no such file or directory");
}

TEST(AnatomyCommand, BadVolumesAreRefusedNamingTheProblem) {
  const fs::path dir = scratch("badvol");
  fs::create_directories(dir);
  AnatomyOptions o;
  auto volume = [&](const std::string& name, int fill, pipeline::Spacing sp) {
    pipeline::Volume v(32, 24, sp);
    EXPECT_TRUE(v.append(cv::Mat(24, 32, CV_8U, cv::Scalar(fill))).is_ok());
    EXPECT_TRUE(pipeline::write_nrrd(dir / name, v).is_ok());
    return dir / name;
  };
  o.input = volume("empty.nrrd", 0, {kUm, kUm, 15});
  expect_refused(o, "no wall in any section");
  o.input = volume("wall.nrrd", 255, {kUm, kUm, 15});
  expect_refused(o, "no lumen in any section");
  {  // one lumen of 3 x 3 px: wall in every 4 x 4 voxel it falls on
    pipeline::Volume v(32, 24, {kUm, kUm, 15});
    cv::Mat m(24, 32, CV_8U, cv::Scalar(255));
    m(cv::Rect(3, 3, 3, 3)).setTo(0);
    EXPECT_TRUE(v.append(m).is_ok());
    EXPECT_TRUE(pipeline::write_nrrd(dir / "tiny.nrrd", v).is_ok());
    o.input = dir / "tiny.nrrd", o.bin = 4;
    expect_refused(o, "no lumen voxel (all wall)");
    o.bin = 0;
    expect_refused(o, "--bin 0: must be 1 to 64");
    o.bin = 2;
  }
  o.input = volume("oblong.nrrd", 255, {0.5, 0.6, 15});
  expect_refused(o, "pixel spacing x 0.5 um != y 0.6 um");
  ASSERT_TRUE(write_file_atomically(dir / "nospacing.nrrd",
                                    std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 1\nencoding: raw\n\n") +
                                        std::string("\x01\x00\x01\x01", 4))
                  .is_ok());
  o.input = dir / "nospacing.nrrd";
  expect_refused(o, "no voxel spacing");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wood3d::cli
