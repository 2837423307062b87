// SPDX-License-Identifier: AGPL-3.0-or-later
// `wood3d anatomy` on inputs whose answers are known (a drawn lattice as a
// process output's masks and as a label NRRD), and on bad input: each refused
// with an error naming the file, key or value, and nothing written.

#include "wood3d/cli/anatomy_command.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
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

// A process output: masks/0000.png .. and a report.json with the pixel size.
fs::path process_output(const std::string& name, const std::vector<int>& indices, const std::string& report) {
  const fs::path dir = scratch(name);
  fs::create_directories(dir / "masks");
  for (int k : indices) {
    char file[32];
    std::snprintf(file, sizeof file, "%04d.png", k);
    EXPECT_TRUE(pipeline::write_png(dir / "masks" / file, image_of(lattice(250))).is_ok());
  }
  EXPECT_TRUE(write_file_atomically(dir / "report.json", report).is_ok());
  return dir;
}

const std::string kReport = R"({"config": {"pixel_spacing_um": {"x": 0.5, "y": 0.5, "z": 15}}})";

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
  for (const char* png : {"sections.png", "thickness_3d.png"}) {
    const Result<ImageU8> img = pipeline::read_image(out / png, 3);
    ASSERT_TRUE(img.is_ok()) << png;
    EXPECT_EQ(img->width, 960) << png;
  }
  // An existing output is kept unless forced.
  EXPECT_FALSE(run_anatomy(o).is_ok());
  o.force = true;
  EXPECT_TRUE(run_anatomy(o).is_ok());
  fs::remove_all(in), fs::remove_all(out);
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

TEST(AnatomyCommand, BadProcessOutputsAreRefusedNamingTheProblem) {
  AnatomyOptions o;
  o.input = process_output("holes", {0, 1, 3}, kReport);
  expect_refused(o, "0002.png is missing");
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
