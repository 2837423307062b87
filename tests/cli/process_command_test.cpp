// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/process_command.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "wood3d/base/file_util.h"
#include "wood3d/cli/anatomy_command.h"
#include "wood3d/cli/input_listing.h"
#include "wood3d/cli/simulate_command.h"
#include "wood3d/pipeline/deformation.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/sim/section_plan.h"
#include "wood3d/pipeline/volume.h"
#include "../support/temp_dir.h"

namespace wood3d::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;  // keeps the key order of the file

constexpr int kSections = 6, kWidth = 320, kHeight = 256;

fs::path scratch(const std::string& name) { return test_support::scratch_path("proc", name); }

// Entries of a directory whose name contains `part` (partial output left behind?).
int entries_containing(const fs::path& dir, const std::string& part) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(part) != std::string::npos) ++n;
  return n;
}

json load(const fs::path& p) { return json::parse(*read_file(p)); }

// One small simulated session with ground truth, made once for the suite.
class Process : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    session_ = new fs::path(scratch("session"));
    SimulateOptions s;
    s.species = sim::Species::kSpruce;
    s.sections = kSections;
    s.seed = 5;
    s.output = *session_;
    s.width = kWidth;
    s.height = kHeight;
    const Status st = run_simulate(s);
    ASSERT_TRUE(st.is_ok()) << st.to_string();
  }
  static void TearDownTestSuite() {
    fs::remove_all(*session_);
    delete session_;
  }
  void TearDown() override {
    for (const fs::path& p : cleanup_) fs::remove_all(p);
  }

  // A copy of the session's section images (no truth, no manifest) to break.
  fs::path copy_of_session(const std::string& name) {
    const fs::path dir = scratch(name);
    fs::create_directories(dir);
    for (int k = 0; k < kSections; ++k) {
      const std::string f = "000" + std::to_string(k) + ".png";
      fs::copy_file(*session_ / f, dir / f);
    }
    cleanup_.push_back(dir);
    return dir;
  }
  ProcessOptions options(const fs::path& input, const std::string& out_name) {
    ProcessOptions o;
    o.input = input;
    o.output = scratch(out_name);
    cleanup_.push_back(o.output);
    return o;
  }

  static fs::path* session_;
  std::vector<fs::path> cleanup_;
};
fs::path* Process::session_ = nullptr;

TEST(NaturalOrder, NumbersCompareByValueAndTheOrderIsTotal) {
  std::vector<std::string> names = {"10.png", "2.png", "1.png", "img10.tif", "img2.tif", "IMG3.tif", "a.png",
                                    "007.png", "7.png", "b1c10.png", "b1c9.png", "100.png", "9.png"};
  std::sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) { return natural_less(a, b); });
  const std::vector<std::string> want = {"1.png",   "2.png",    "007.png",   "7.png",    "9.png",
                                         "10.png",  "100.png",  "a.png",     "b1c9.png", "b1c10.png",
                                         "img2.tif", "IMG3.tif", "img10.tif"};
  EXPECT_EQ(names, want);
  for (const std::string& a : want) {
    EXPECT_FALSE(natural_less(a, a)) << a;
    for (const std::string& b : want)
      if (a != b) {
        EXPECT_NE(natural_less(a, b), natural_less(b, a)) << a << " vs " << b;
      }
  }
  EXPECT_TRUE(natural_less("s2", "s10"));
  EXPECT_TRUE(natural_less("s", "s0"));
  EXPECT_TRUE(natural_less("section_99_b.png", "section_100_a.png"));
  EXPECT_TRUE(natural_less("99999999999999999999998.png", "99999999999999999999999.png")) << "beyond 64 bits";
}

TEST(NaturalOrder, OnlyImageFilesInTheDirectoryAreSections) {
  for (const char* yes : {"a.png", "b.PNG", "c.tif", "d.TIFF", "e.jpg", "f.JPEG", "g.bmp", "1.2.png"})
    EXPECT_TRUE(is_section_image_name(yes)) << yes;
  for (const char* no : {"manifest.json", "notes.txt", ".hidden.png", "._0001.png", "png", "a.png.bak", "a.gif", ""})
    EXPECT_FALSE(is_section_image_name(no)) << no;

  const fs::path dir = scratch("listing");
  fs::create_directories(dir / "truth");
  fs::create_directories(dir / "dir.png");
  for (const char* f : {"10.png", "2.png", "1.PNG", "x.TIFF", "y.jpeg", "manifest.json", "notes.txt", ".hidden.png",
                        "truth/0.png"})
    ASSERT_TRUE(write_file_atomically(dir / f, std::string("x")).is_ok());
  Result<std::vector<fs::path>> files = list_section_images(dir);
  ASSERT_TRUE(files.is_ok()) << files.status().to_string();
  std::vector<std::string> names;
  for (const fs::path& p : *files) names.push_back(p.filename().string());
  EXPECT_EQ(names, (std::vector<std::string>{"1.PNG", "2.png", "10.png", "x.TIFF", "y.jpeg"}));
  fs::remove_all(dir);
}

TEST_F(Process, MissingOrEmptyInputFailsNamingItAndCreatesNothing) {
  const fs::path missing = scratch("missing");
  ProcessOptions o = options(missing, "out-missing");
  Status s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find(missing.string() + ": no such directory"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(o.output));

  const fs::path empty = scratch("empty");
  fs::create_directories(empty / "sub");
  cleanup_.push_back(empty);
  ASSERT_TRUE(write_file_atomically(empty / "manifest.json", std::string("{}")).is_ok());
  o.input = empty;
  s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find(empty.string() + ": no section images"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(o.output));
  EXPECT_EQ(entries_containing(o.output.parent_path(), o.output.filename().string()), 0) << "no partial directory";
}

TEST_F(Process, ACorruptFileIsNamedOrSkippedAndRecorded) {
  const fs::path in = copy_of_session("corrupt");
  ASSERT_TRUE(write_file_atomically(in / "0002.png", std::string("\x89PNG\r\n\x1a\n this is not a PNG")).is_ok());
  ProcessOptions o = options(in, "out-corrupt");
  const Status s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kCorrupt);
  EXPECT_NE(s.message().find((in / "0002.png").string()), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("--skip-bad"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(o.output));

  o.skip_bad = true;
  ProcessSummary summary;
  ASSERT_TRUE(run_process(o, &summary).is_ok());
  EXPECT_EQ(summary.sections, kSections - 1);
  ASSERT_EQ(summary.skipped.size(), 1u);
  EXPECT_EQ(summary.skipped[0].file, "0002.png");
  const json report = load(o.output / "report.json");
  ASSERT_EQ(report["skipped"].size(), 1u);
  EXPECT_EQ(report["skipped"][0]["file"], "0002.png");
  EXPECT_NE(report["skipped"][0]["reason"].get<std::string>().find("not a readable image"), std::string::npos);
  EXPECT_EQ(report["summary"]["skipped_files"], 1);
  // Push indices close the gap; the file names say which input each one is.
  const json t = load(o.output / "transforms.json");
  ASSERT_EQ(t["sections"].size(), static_cast<std::size_t>(kSections - 1));
  const std::vector<std::string> files = {"0000.png", "0001.png", "0003.png", "0004.png", "0005.png"};
  for (std::size_t k = 0; k < files.size(); ++k) {
    EXPECT_EQ(t["sections"][k]["index"], k);
    EXPECT_EQ(t["sections"][k]["file"], files[k]);
  }
  EXPECT_TRUE(fs::exists(o.output / "masks" / "0004.png"));
  EXPECT_FALSE(fs::exists(o.output / "masks" / "0005.png"));
}

TEST_F(Process, ASizeMismatchIsNamedOrSkipped) {
  const fs::path in = copy_of_session("size");
  ASSERT_TRUE(pipeline::write_png(in / "0003.png", ImageU8(100, 80, 3, 128)).is_ok());
  ProcessOptions o = options(in, "out-size");
  const Status s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("0003.png: image is 100x80, but the first section (0000.png) is 320x256"),
            std::string::npos)
      << s.message();
  EXPECT_FALSE(fs::exists(o.output));
  o.skip_bad = true;
  ProcessSummary summary;
  ASSERT_TRUE(run_process(o, &summary).is_ok());
  ASSERT_EQ(summary.skipped.size(), 1u);
  EXPECT_EQ(summary.skipped[0].file, "0003.png");
  EXPECT_NE(summary.skipped[0].reason.find("100x80"), std::string::npos);
  EXPECT_EQ(summary.volume_depth, kSections - 1);
}

TEST_F(Process, AnExistingOutputIsUntouchedWithoutForce) {
  ProcessOptions o = options(*session_, "out-exists");
  fs::create_directories(o.output);
  ASSERT_TRUE(write_file_atomically(o.output / "mine.txt", std::string("keep me")).is_ok());
  const Status s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("already exists"), std::string::npos) << s.message();
  EXPECT_EQ(*read_file(o.output / "mine.txt"), "keep me");
  EXPECT_FALSE(fs::exists(o.output / "transforms.json"));

  o.force = true;
  ASSERT_TRUE(run_process(o).is_ok());
  EXPECT_FALSE(fs::exists(o.output / "mine.txt")) << "--force replaces the directory as a whole";
  EXPECT_TRUE(fs::exists(o.output / "transforms.json"));
}

TEST_F(Process, TheInputIsNeverTheOutput) {
  // Nested so that even a broken guard could only ever replace `parent`.
  const fs::path parent = scratch("self");
  cleanup_.push_back(parent);
  fs::create_directories(parent / "in");
  for (int k = 0; k < 2; ++k) {
    const std::string f = "000" + std::to_string(k) + ".png";
    fs::copy_file(*session_ / f, parent / "in" / f);
  }
  ProcessOptions o = options(parent / "in", "unused");
  o.force = true;
  o.output = parent / "in";
  Status s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("is the input directory"), std::string::npos) << s.message();
  o.output = parent / "in" / "..";
  s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("contains the input directory"), std::string::npos) << s.message();
  EXPECT_TRUE(fs::exists(parent / "in" / "0001.png"));
  // An output inside the input is fine: subdirectories are not sections.
  o.output = parent / "in" / "out";
  ASSERT_TRUE(run_process(o).is_ok());
  EXPECT_EQ(load(o.output / "transforms.json")["sections"].size(), 2u);
}

TEST_F(Process, AnInterruptedRunLeavesNothing) {
  ProcessOptions o = options(*session_, "out-interrupted");
  int seen = 0;
  o.on_section = [&](int done, int total) {
    seen = done;
    EXPECT_EQ(total, kSections);
    if (done == 2) std::raise(SIGINT);  // our handler is installed: it only sets the flag
  };
  const Status s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kCancelled);
  EXPECT_EQ(seen, 2) << "the run stops at the next section";
  EXPECT_FALSE(fs::exists(o.output));
  EXPECT_EQ(entries_containing(o.output.parent_path(), "out-interrupted"), 0) << "no partial directory";
}

// A section's true conditions, as the simulator's manifest lists them: the
// slide's pose and the section's distortion.
sim::SectionConditions conditions_from(const json& c) {
  sim::SectionConditions out;
  const json& p = c["pose"];
  out.pose = {p["shift_x_px"].get<double>(), p["shift_y_px"].get<double>(), p["rotation_deg"].get<double>(),
              p["scale"].get<double>()};
  const json& d = c["distortion"];
  out.distortion.compression = d["compression"].get<double>();
  out.distortion.knife_angle_rad = d["knife_angle_rad"].get<double>();
  for (const json& w : d["waves"])
    out.distortion.waves.push_back({w["amplitude_um"][0].get<double>(), w["amplitude_um"][1].get<double>(),
                                    w["wave_vector_rad_per_um"][0].get<double>(),
                                    w["wave_vector_rad_per_um"][1].get<double>(), w["phase_rad"].get<double>()});
  for (const json& w : d["wrinkles"])
    out.distortion.wrinkles.push_back({w["point_um"][0].get<double>(), w["point_um"][1].get<double>(),
                                       w["normal"][0].get<double>(), w["normal"][1].get<double>(),
                                       w["width_um"].get<double>(), w["amplitude_um"].get<double>()});
  for (const json& t : d["stretches"])
    out.distortion.stretches.push_back({t["centre_um"][0].get<double>(), t["centre_um"][1].get<double>(),
                                        t["radius_um"].get<double>(), t["amplitude_um"].get<double>()});
  return out;
}

// The whole map of a section as written (matrix and field file, read
// back), against the simulator's truth through the block on a 16 px grid:
// where each reference pixel comes from in the section's image, less where
// it truly does (NaN where the image does not show it). The truth's frame
// is section 0's pose and compression without its waves: the stack keeps its
// sections' mean shape, not section 0's.
std::vector<Point2> map_residuals(const fs::path& output, const json& section, const json& truth, int k) {
  sim::SectionConditions frame = conditions_from(truth["sections"][0]["conditions"]);
  frame.distortion.waves.clear();
  frame.distortion.wrinkles.clear();
  frame.distortion.stretches.clear();
  pipeline::DisplacementField field;
  if (section["field"].is_string()) {
    Result<pipeline::DisplacementField> read = pipeline::read_field((output / section["field"].get<std::string>()).string());
    EXPECT_TRUE(read.is_ok()) << read.status().to_string();
    if (read.is_ok()) field = std::move(*read);
  }
  const json& m = section["matrix"];
  Affine2 a;
  for (int row = 0; row < 2; ++row)
    for (int col = 0; col < 3; ++col) a.m[static_cast<std::size_t>(row)][static_cast<std::size_t>(col)] = m[row][col].get<double>();
  const Affine2 back = a.inverse();
  const sim::SectionConditions here = conditions_from(truth["sections"][static_cast<std::size_t>(k)]["conditions"]);
  std::vector<Point2> residual;
  for (int y = 16; y < kHeight - 16; y += 16)
    for (int x = 16; x < kWidth - 16; x += 16) {
      const Point2 r{double(x), double(y)};
      const Point2 t_src = here.block_to_image(frame.image_to_block(r, kWidth, kHeight), kWidth, kHeight);
      const Point2 v = field.at(r);
      const Point2 e = back.apply({r.x + v.x, r.y + v.y});
      const bool shown = t_src.x >= 0 && t_src.y >= 0 && t_src.x <= kWidth - 1 && t_src.y <= kHeight - 1;
      residual.push_back(shown ? Point2{e.x - t_src.x, e.y - t_src.y} : Point2{NAN, NAN});
    }
  return residual;
}

// Per section, the median and the largest distance of its residuals from
// the stack's shape (the mean residual of all given sections per point).
std::vector<std::pair<double, double>> beyond_shape(const std::vector<std::vector<Point2>>& residuals) {
  std::vector<std::pair<double, double>> out;
  for (std::size_t k = 0; k < residuals.size(); ++k) {
    std::vector<double> errors;
    for (std::size_t g = 0; g < residuals[k].size(); ++g) {
      double mx = 0, my = 0;
      int n = 0;
      for (const std::vector<Point2>& other : residuals)
        if (!std::isnan(other[g].x)) mx += other[g].x, my += other[g].y, ++n;
      if (n == static_cast<int>(residuals.size()))
        errors.push_back(std::hypot(residuals[k][g].x - mx / n, residuals[k][g].y - my / n));
    }
    std::sort(errors.begin(), errors.end());
    out.push_back(errors.size() < 50 ? std::pair{1e9, 1e9} : std::pair{errors[errors.size() / 2], errors.back()});
  }
  return out;
}

TEST_F(Process, TransformsFollowTheSchemaAndMatchTheGroundTruth) {
  ProcessOptions o = options(*session_, "out-schema");
  ProcessSummary summary;
  ASSERT_TRUE(run_process(o, &summary).is_ok());
  EXPECT_EQ(summary.sections, kSections);
  const json t = load(o.output / "transforms.json");
  const json truth = load(*session_ / "manifest.json");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t["reference"], 0);
  EXPECT_TRUE(t["field_format"].is_string());
  ASSERT_EQ(t["sections"].size(), static_cast<std::size_t>(kSections));
  std::vector<std::vector<Point2>> residuals;  // per good section after section 0
  for (int k = 0; k < kSections; ++k) {
    const json& s = t["sections"][static_cast<std::size_t>(k)];
    std::vector<std::string> keys;
    for (auto it = s.begin(); it != s.end(); ++it) keys.push_back(it.key());
    EXPECT_EQ(keys, (std::vector<std::string>{"index", "file", "matrix", "field", "confidence", "verdict"}));
    EXPECT_EQ(s["index"], k);
    EXPECT_EQ(s["file"], truth["sections"][static_cast<std::size_t>(k)]["file"]);
    const double c = s["confidence"].get<double>();
    EXPECT_GE(c, 0.0);
    EXPECT_LE(c, 1.0);
    const std::string v = s["verdict"].get<std::string>();
    EXPECT_TRUE(v == "ok" || v == "low_confidence" || v == "failed") << v;
    ASSERT_EQ(s["matrix"].size(), 2u);
    ASSERT_EQ(s["matrix"][0].size(), 3u);
    ASSERT_EQ(s["matrix"][1].size(), 3u);
    if (v != "ok" || k == 0) continue;
    EXPECT_TRUE(s["field"].is_string()) << "section " << k << ": the sections are distorted";
    residuals.push_back(map_residuals(o.output, s, truth, k));
  }
  ASSERT_GE(residuals.size(), 3u);
  // Each section against the stack's shape. In the first sections of a
  // stack the shape still moves towards the sections' mean by a pixel or
  // so (docs/pipeline.md): hence 1.5.
  for (const auto& [median, largest] : beyond_shape(residuals)) {
    EXPECT_LT(median, 1.5) << "median error of the whole map beyond the stack's shape";
    EXPECT_LT(largest, 4.0) << "largest error of the whole map beyond the stack's shape";
  }
  const json& m0 = t["sections"][0]["matrix"];
  EXPECT_EQ(m0, json::parse("[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]"));
  EXPECT_EQ(t["sections"][0]["confidence"], 1.0);
  EXPECT_TRUE(t["sections"][0]["field"].is_null());
}

// --elastic global: the whole stack's mean shape for every section, section
// 0 included, so the sections agree better than the incremental pass's
// (whose section 0 keeps its own distortion and whose first sections move
// towards the mean).
TEST_F(Process, TheGlobalPassPutsEverySectionSection0TooIntoOneShape) {
  std::vector<double> medians[2];
  for (const bool global : {false, true}) {
    ProcessOptions o = options(*session_, global ? "out-global" : "out-incremental");
    o.elastic_global = global;
    ASSERT_TRUE(run_process(o).is_ok());
    const json t = load(o.output / "transforms.json");
    const json truth = load(*session_ / "manifest.json");
    std::vector<std::vector<Point2>> residuals;
    for (int k = 0; k < kSections; ++k) {
      const json& s = t["sections"][static_cast<std::size_t>(k)];
      if (s["verdict"] != "ok") continue;
      residuals.push_back(map_residuals(o.output, s, truth, k));
    }
    ASSERT_GE(residuals.size(), 4u);
    for (const auto& [median, largest] : beyond_shape(residuals)) medians[global].push_back(median);
    EXPECT_EQ(t["sections"][0]["field"].is_string(), global) << "section 0 gets a field in the global pass only";
    const json r = load(o.output / "report.json");
    EXPECT_EQ(r["config"]["deformation"]["pass"], global ? "global" : "incremental");
  }
  const double incremental_worst = *std::max_element(medians[0].begin(), medians[0].end());
  const double global_worst = *std::max_element(medians[1].begin(), medians[1].end());
  EXPECT_LT(global_worst, 1.0) << "every section within a pixel of the stack's shape (median)";
  EXPECT_LT(global_worst, 0.7 * incremental_worst);
}

TEST_F(Process, TheReportAddsUp) {
  ProcessOptions o = options(*session_, "out-report");
  ASSERT_TRUE(run_process(o).is_ok());
  const json r = load(o.output / "report.json");
  const json& sections = r["sections"];
  ASSERT_EQ(sections.size(), static_cast<std::size_t>(kSections));
  std::vector<double> totals;
  int ok = 0, low = 0, failed = 0;
  double reg = 0, unreg = 0;
  for (const json& s : sections) {
    const json& t = s["timings_ms"];
    const double sum = t["normalise"].get<double>() + t["inspect"].get<double>() + t["threshold"].get<double>() + t["register"].get<double>() +
                       t["elastic"].get<double>() + t["segment"].get<double>() + t["label"].get<double>() + t["append"].get<double>();
    EXPECT_NEAR(t["pipeline"].get<double>(), sum, 1e-9);
    ASSERT_TRUE(s["anomalies"].is_array());
    for (const json& a : s["anomalies"]) {
      const std::string kind = a["kind"].get<std::string>();
      EXPECT_TRUE(kind == "opaque" || kind == "double_layer") << kind;
      EXPECT_GT(a["area_px"].get<int>(), 0);
      const json& box = a["box"];
      ASSERT_EQ(box.size(), 4u);
      EXPECT_GE(box[0].get<int>(), 0);
      EXPECT_LE(box[0].get<int>() + box[2].get<int>(), kWidth);
      EXPECT_LE(box[1].get<int>() + box[3].get<int>(), kHeight);
      if (a["serious"].get<bool>()) {
        EXPECT_NE(s["verdict"].get<std::string>(), "ok") << s.dump();
      }
    }
    EXPECT_GT(t["read"].get<double>(), 0);
    EXPECT_GT(t["write"].get<double>(), 0);
    totals.push_back(t["pipeline"].get<double>());
    const double p = s["porosity"].get<double>();
    EXPECT_GT(p, 0.05);
    EXPECT_LT(p, 0.95);
    EXPECT_GT(s["lumens"].get<int>(), 0);
    EXPECT_GE(s["threshold"]["smoothed"].get<double>(), 0);
    const std::string v = s["verdict"];
    (v == "ok" ? ok : v == "low_confidence" ? low : failed)++;
    if (s["index"] == 0) {
      EXPECT_TRUE(s["continuity"]["registered"].is_null());
    } else {
      reg += s["continuity"]["registered"].get<double>();
      unreg += s["continuity"]["unregistered"].get<double>();
    }
  }
  const json& sum = r["summary"];
  EXPECT_EQ(sum["sections"], kSections);
  EXPECT_EQ(sum["verdicts"]["ok"], ok);
  EXPECT_EQ(sum["verdicts"]["low_confidence"], low);
  EXPECT_EQ(sum["verdicts"]["failed"], failed);
  std::sort(totals.begin(), totals.end());
  EXPECT_DOUBLE_EQ(sum["pipeline_ms_per_section"]["median"].get<double>(), 0.5 * (totals[2] + totals[3]));
  EXPECT_DOUBLE_EQ(sum["pipeline_ms_per_section"]["p95"].get<double>(), totals[5]) << "nearest rank of 6";
  EXPECT_NEAR(sum["continuity_mean"]["registered"].get<double>(), reg / (kSections - 1), 1e-12);
  EXPECT_NEAR(sum["continuity_mean"]["unregistered"].get<double>(), unreg / (kSections - 1), 1e-12);
  EXPECT_GT(reg, unreg) << "the simulated sections move; registration must make consecutive lumens overlap more";
  EXPECT_EQ(sum["volume"]["sizes"], json::parse("[320, 256, 6]"));
  EXPECT_EQ(sum["volume"]["voxels"], 320 * 256 * 6);
  EXPECT_EQ(sum["volume"]["bytes"], 320 * 256 * 6);
  EXPECT_EQ(sum["volume"]["file_bytes"].get<std::size_t>(), fs::file_size(o.output / "volume.nrrd"));
  EXPECT_EQ(r["skipped"].size(), 0u);
}

TEST_F(Process, TheVolumeMatchesTheMasksWithBinningAndRoi) {
  ProcessOptions o = options(*session_, "out-volume");
  o.pipeline.roi = {40, 32, 200, 160};
  o.pipeline.spacing = {0.5, 0.25, 12.0};
  ASSERT_TRUE(run_process(o).is_ok());
  Result<pipeline::Volume> v = pipeline::read_nrrd(o.output / "volume.nrrd");
  ASSERT_TRUE(v.is_ok()) << v.status().to_string();
  EXPECT_EQ(v->width(), 200);
  EXPECT_EQ(v->height(), 160);
  EXPECT_EQ(v->depth(), kSections);
  EXPECT_DOUBLE_EQ(v->spacing().x_um, 0.5);
  EXPECT_DOUBLE_EQ(v->spacing().y_um, 0.25);
  EXPECT_DOUBLE_EQ(v->spacing().z_um, 12.0);
  // Unbinned, every voxel is its mask pixel.
  for (int z = 0; z < kSections; ++z) {
    Result<ImageU8> mask = pipeline::read_image(o.output / "masks" / ("000" + std::to_string(z) + ".png"), 1);
    ASSERT_TRUE(mask.is_ok());
    ASSERT_EQ(mask->width, 200);
    ASSERT_EQ(mask->height, 160);
    int differ = 0;
    for (int y = 0; y < 160; ++y)
      for (int x = 0; x < 200; ++x) differ += (mask->at(x, y) != 0) != (v->at(x, y, z) != 0);
    EXPECT_EQ(differ, 0) << "slice " << z;
  }

  ProcessOptions b = options(*session_, "out-volume-bin");
  b.pipeline.roi = {40, 32, 200, 160};
  b.pipeline.bin = 2;
  ASSERT_TRUE(run_process(b).is_ok());
  Result<pipeline::Volume> vb = pipeline::read_nrrd(b.output / "volume.nrrd");
  ASSERT_TRUE(vb.is_ok()) << vb.status().to_string();
  EXPECT_EQ(vb->width(), 100);
  EXPECT_EQ(vb->height(), 80);
  EXPECT_EQ(vb->depth(), kSections);
  EXPECT_DOUBLE_EQ(vb->spacing().x_um, 0.94) << "spacing includes the binning";
  EXPECT_DOUBLE_EQ(vb->spacing().y_um, 0.94);
  EXPECT_DOUBLE_EQ(vb->spacing().z_um, 15.0);
  // The binned wall fraction stays close to the unbinned one.
  double full = 0, binned = 0;
  for (std::uint8_t l : v->labels()) full += l;
  for (std::uint8_t l : vb->labels()) binned += l;
  EXPECT_NEAR(binned / static_cast<double>(vb->bytes()), full / static_cast<double>(v->bytes()), 0.03);
  const std::string header = read_file(b.output / "volume.nrrd")->substr(0, 2000);
  EXPECT_NE(header.find("# roi (x y w h, reference pixels): 40 32 200 160\n"), std::string::npos) << header;
  EXPECT_NE(header.find("# bin: 2\n"), std::string::npos);
  EXPECT_NE(header.find("# motion model: affine\n"), std::string::npos);
  EXPECT_NE(header.find("# sections: 6\n"), std::string::npos);
}

// Beside each mask, where the section's image reaches in it: the mask is
// 0 (lumen or void) wherever it does not. `wood3d anatomy` measures within
// it; without it, the void a moved section leaves at the border (these
// frames are 0.018 mm^2 in all: every void is under 0.1 mm^2) is guessed to
// be lumen and the porosity is higher.
TEST_F(Process, EachMaskHasItsCoverageAndAnatomyMeasuresWithinIt) {
  ProcessOptions o = options(*session_, "out-coverage");
  ASSERT_TRUE(run_process(o).is_ok());
  int uncovered_total = 0, sections_with_void = 0;
  for (int z = 0; z < kSections; ++z) {
    const std::string name = "000" + std::to_string(z) + ".png";
    Result<ImageU8> mask = pipeline::read_image(o.output / "masks" / name, 1);
    Result<ImageU8> coverage = pipeline::read_image(o.output / "coverage" / name, 1);
    ASSERT_TRUE(mask.is_ok() && coverage.is_ok()) << name;
    ASSERT_EQ(coverage->width, kWidth);
    ASSERT_EQ(coverage->height, kHeight);
    // The warp blends the frame's first uncovered pixel with the section's
    // edge: wall there, one pixel off the coverage at most.
    cv::Mat near;
    cv::dilate(pipeline::as_mat(*coverage), near, cv::Mat::ones(3, 3, CV_8U));
    int uncovered = 0, wall_outside = 0, other = 0;
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        const std::uint8_t c = coverage->at(x, y);
        uncovered += c == 0;
        other += c != 0 && c != 255;
        wall_outside += near.at<std::uint8_t>(y, x) == 0 && mask->at(x, y) != 0;
      }
    EXPECT_EQ(other, 0) << name << ": 255 covered, 0 not";
    // Runs (PngCompression::kRuns): a quarter of Huffman coding's floor, one bit a pixel, at most.
    EXPECT_LT(fs::file_size(o.output / "coverage" / name), kWidth * kHeight / 8 / 4) << name;
    EXPECT_EQ(wall_outside, 0) << name;
    if (z == 0) {
      EXPECT_EQ(uncovered, 0) << "section 0 is the reference frame";
    }
    uncovered_total += uncovered;
    sections_with_void += uncovered > 0;
  }
  EXPECT_GE(sections_with_void, kSections - 2) << "the simulated sections move: most leave some of the frame uncovered";

  AnatomyOptions a;
  a.input = o.output;
  a.output = scratch("out-coverage-anatomy");
  cleanup_.push_back(a.output);
  AnatomySummary pipeline_coverage, guessed;
  ASSERT_TRUE(run_anatomy(a, &pipeline_coverage).is_ok());
  EXPECT_EQ(load(a.output / "anatomy.json")["input"]["coverage"], "pipeline");
  fs::remove_all(o.output / "coverage");
  a.force = true;
  ASSERT_TRUE(run_anatomy(a, &guessed).is_ok());
  EXPECT_EQ(load(a.output / "anatomy.json")["input"]["coverage"], "guessed from the masks");
  // The pipeline's own porosity is the lumen share of the same coverage
  // (report.json); anatomy's differs by its 2 um^2 noise floor and the wall
  // on the coverage's edge.
  double reported = 0;
  const json report = load(o.output / "report.json");
  for (const json& sec : report["sections"]) reported += sec["porosity"].get<double>() / kSections;
  std::printf("porosity (mean over %d sections): %.5f within the pipeline's coverage, %.5f guessed from the masks, "
              "%.5f the pipeline's own; %d px uncovered in all\n",
              kSections, pipeline_coverage.porosity_mean, guessed.porosity_mean, reported, uncovered_total);
  EXPECT_NEAR(pipeline_coverage.porosity_mean, reported, 0.001);
  EXPECT_GT(guessed.porosity_mean, reported + 0.1) << "the void counted as lumen";
}

TEST_F(Process, PreviewsShowTheRegistrationImproving) {
  ProcessOptions o = options(*session_, "out-preview");
  ASSERT_TRUE(run_process(o).is_ok());
  // Six sections: pairs (0, 1) and the middle (2, 3); sections 0 and 2.
  // And one picture of the field of every section that has one.
  std::vector<std::string> names, fields;
  for (const auto& e : fs::directory_iterator(o.output / "preview"))
    (e.path().filename().string().rfind("field_", 0) == 0 ? fields : names).push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  std::sort(fields.begin(), fields.end());
  std::vector<std::string> with_field;
  const json transforms = load(o.output / "transforms.json");
  for (const json& s : transforms["sections"])
    if (s["field"].is_string()) with_field.push_back("field_000" + std::to_string(s["index"].get<int>()) + ".png");
  EXPECT_EQ(fields, with_field);
  EXPECT_GE(fields.size(), 3u);
  EXPECT_EQ(names, (std::vector<std::string>{"overlay_after_0000.png", "overlay_after_0002.png",
                                             "overlay_before_0000.png", "overlay_before_0002.png",
                                             "segmentation_0000.png", "segmentation_0002.png", "stack_plot.png"}));
  Result<ImageU8> plot = pipeline::read_image(o.output / "preview" / "stack_plot.png", 3);
  ASSERT_TRUE(plot.is_ok());
  EXPECT_EQ(plot->width, 960);
  EXPECT_EQ(plot->height, 480);
  // Magenta or green = wall in one section only. Counted in the image part
  // above the caption strip, ignoring grey (not covered).
  auto one_sided_fraction = [](const ImageU8& img) {
    int one = 0, counted = 0;
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        const int r = img.at(x, y, 0), g = img.at(x, y, 1);
        if (r == 90 && g == 90) continue;
        ++counted;
        one += (r > 128) != (g > 128);
      }
    return static_cast<double>(one) / counted;
  };
  for (const char* tag : {"0000", "0002"}) {
    Result<ImageU8> before = pipeline::read_image(o.output / "preview" / ("overlay_before_" + std::string(tag) + ".png"), 3);
    Result<ImageU8> after = pipeline::read_image(o.output / "preview" / ("overlay_after_" + std::string(tag) + ".png"), 3);
    ASSERT_TRUE(before.is_ok() && after.is_ok());
    EXPECT_EQ(before->width, kWidth);
    EXPECT_GT(before->height, kHeight) << "caption strip below";
    const double b = one_sided_fraction(*before), a = one_sided_fraction(*after);
    EXPECT_GT(b, 0.10) << tag << ": the sections move between cuts";
    EXPECT_LT(a, 0.05) << tag << ": after registration the walls coincide";
  }
}

TEST_F(Process, SixteenBitGreyTiffsAreSectionsToo) {
  const fs::path in = scratch("tiff16");
  fs::create_directories(in);
  cleanup_.push_back(in);
  for (int k = 0; k < 3; ++k) {
    const cv::Mat bgr = cv::imread((*session_ / ("000" + std::to_string(k) + ".png")).string(), cv::IMREAD_COLOR);
    cv::Mat grey, wide;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(wide, CV_16U, 257.0);
    ASSERT_TRUE(cv::imwrite((in / ("s" + std::to_string(k * 5) + ".TIF")).string(), wide));
  }
  ProcessOptions o = options(in, "out-tiff16");
  o.pipeline.colour = pipeline::ColourMode::kGrey;
  ProcessSummary summary;
  const Status s = run_process(o, &summary);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(summary.sections, 3);
  const json t = load(o.output / "transforms.json");
  EXPECT_EQ(t["sections"][1]["file"], "s5.TIF");
  EXPECT_EQ(t["sections"][2]["file"], "s10.TIF") << "natural order: s5 before s10";
  Result<ImageU8> reg = pipeline::read_image(o.output / "registered" / "0000.png", 3);
  ASSERT_TRUE(reg.is_ok());
  EXPECT_EQ(reg->at(100, 100, 0), reg->at(100, 100, 1)) << "grey input becomes three equal channels";
}

// A small PNG may declare a huge image: refused from its header, before it
// is decoded, and skipped by --skip-bad like any other bad file.
TEST_F(Process, AnImageDeclaringMorePixelsThanAllowedIsRefusedBeforeDecoding) {
  const fs::path in = copy_of_session("huge");
  Result<std::string> png = read_file(in / "0003.png");
  ASSERT_TRUE(png.is_ok());
  std::string bytes = *png;
  const unsigned char size[8] = {0, 0, 0x4e, 0x20, 0, 0, 0x4e, 0x20};  // 20000 x 20000 in IHDR
  for (int i = 0; i < 8; ++i) bytes[static_cast<std::size_t>(16 + i)] = static_cast<char>(size[i]);
  ASSERT_TRUE(write_file_atomically(in / "0003.png", bytes).is_ok());
  ProcessOptions o = options(in, "out-huge");
  Status s = run_process(o);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("0003.png: the header declares 20000x20000 pixels, more than the 100000000 allowed (--max-pixels)"),
            std::string::npos)
      << s.message();
  o.skip_bad = true;
  ProcessSummary summary;
  ASSERT_TRUE(run_process(o, &summary).is_ok());
  ASSERT_EQ(summary.skipped.size(), 1u);
  EXPECT_EQ(summary.skipped[0].file, "0003.png");
  // The limit is the caller's: below the camera's own size every file is refused.
  ProcessOptions small = options(copy_of_session("huge-limit"), "out-huge-limit");
  small.max_pixels = 1000;
  s = run_process(small);
  EXPECT_NE(s.message().find("more than the 1000 allowed"), std::string::npos) << s.message();
}

TEST_F(Process, ImagesTooSmallToRegisterAreRefusedClearly) {
  for (int side : {1, 8}) {
    const fs::path in = scratch("tiny" + std::to_string(side));
    fs::create_directories(in);
    cleanup_.push_back(in);
    for (int k = 0; k < 2; ++k)
      ASSERT_TRUE(pipeline::write_png(in / ("000" + std::to_string(k) + ".png"), ImageU8(side, side, 3, 100)).is_ok());
    ProcessOptions o = options(in, "out-tiny" + std::to_string(side));
    const Status st = run_process(o);
    EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument);
    const std::string want = "0000.png: image is " + std::to_string(side) + "x" + std::to_string(side) +
                             ", sections must be at least 32x32 pixels";
    EXPECT_NE(st.message().find(want), std::string::npos) << st.message();
    EXPECT_EQ(st.message().find("OpenCV"), std::string::npos) << st.message();
    EXPECT_FALSE(fs::exists(o.output));
  }
}

// A Fiji stack saved as one multi-page TIFF: its pages are the sections, in
// page order, and give the volume the separate files give.
TEST_F(Process, AMultiPageTiffIsAStackOfSectionsInPageOrder) {
  const fs::path in = scratch("multipage");
  fs::create_directories(in);
  cleanup_.push_back(in);
  std::vector<cv::Mat> pages;
  for (int k = 0; k < kSections; ++k) pages.push_back(cv::imread((*session_ / ("000" + std::to_string(k) + ".png")).string(), cv::IMREAD_COLOR));
  ASSERT_TRUE(cv::imwritemulti((in / "stack.tif").string(), pages));
  ProcessOptions o = options(in, "out-multipage");
  ProcessSummary summary;
  const Status s = run_process(o, &summary);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(summary.sections, kSections);
  const json t = load(o.output / "transforms.json");
  EXPECT_EQ(t["sections"][0]["file"], "stack.tif[0]");
  EXPECT_EQ(t["sections"][5]["file"], "stack.tif[5]");
  ProcessOptions files = options(copy_of_session("multipage-files"), "out-multipage-files");
  ASSERT_TRUE(run_process(files).is_ok());
  Result<pipeline::Volume> a = pipeline::read_nrrd(o.output / "volume.nrrd");
  Result<pipeline::Volume> b = pipeline::read_nrrd(files.output / "volume.nrrd");
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  EXPECT_EQ(a->labels(), b->labels()) << "the pages are the same sections as the files";
}

TEST(ProcessArguments, RoiSpacingAndLimitsAreChecked) {
  Result<pipeline::Roi> roi = parse_roi("10,20,300,200");
  ASSERT_TRUE(roi.is_ok());
  EXPECT_EQ(roi->x, 10);
  EXPECT_EQ(roi->y, 20);
  EXPECT_EQ(roi->width, 300);
  EXPECT_EQ(roi->height, 200);
  for (const char* bad : {"10,20,300", "10,20,300,200,1", "a,b,c,d", "10,20,0,200", "-1,0,10,10", "1.5,0,10,10", "",
                          "10,20,300,200,"})
    EXPECT_EQ(parse_roi(bad).status().code(), ErrorCode::kInvalidArgument) << bad;
  Result<pipeline::Spacing> sp = parse_spacing("0.47,0.5,15");
  ASSERT_TRUE(sp.is_ok());
  EXPECT_EQ(sp->y_um, 0.5);
  EXPECT_EQ(sp->z_um, 15.0);
  for (const char* bad : {"0.47,0.47", "0,1,1", "1,1,-15", "1,1,x", "1,1,inf"})
    EXPECT_EQ(parse_spacing(bad).status().code(), ErrorCode::kInvalidArgument) << bad;

  ProcessOptions o;
  o.input = "/nonexistent-in";
  o.output = "/nonexistent-out";
  o.pipeline.bin = 0;
  Status s = run_process(o);
  EXPECT_NE(s.message().find("--bin = 0"), std::string::npos) << s.message();
  o.pipeline.bin = 1;
  o.pipeline.threshold.th1 = 0.8;
  o.pipeline.threshold.th2 = 0.2;
  s = run_process(o);
  EXPECT_NE(s.message().find("--th1 = 0.8 must be below --th2 = 0.2"), std::string::npos) << s.message();
  o.pipeline.threshold = {};
  o.pipeline.keyframe_interval = 0;
  s = run_process(o);
  EXPECT_NE(s.message().find("--keyframe-interval = 0"), std::string::npos) << s.message();
}

// What main used to check alone: every combination of the command line's
// words, as the command itself now checks them.
TEST(ProcessArguments, TheCommandLineIsCheckedByTheCommand) {
  ProcessArgs a;
  a.options.input = "/in";
  a.options.output = "/out";
  a.threshold = "binary";
  a.th1 = 0.1;
  a.k = 2.5;
  a.motion = "rigid";
  a.deformation = "none";
  a.roi = "1,2,30,40";
  a.spacing = "0.5,0.5,10";
  a.no_prefilter = true;
  Result<ProcessOptions> o = process_options(a);
  ASSERT_TRUE(o.is_ok()) << o.status().to_string();
  EXPECT_EQ(o->pipeline.threshold.method, pipeline::ThresholdMethod::kBinary);
  EXPECT_EQ(o->pipeline.threshold.th1, 0.1);
  EXPECT_FALSE(o->pipeline.threshold.th2.has_value());
  EXPECT_EQ(o->pipeline.threshold.k, 2.5);
  EXPECT_EQ(o->pipeline.motion, pipeline::MotionModel::kRigid);
  EXPECT_EQ(o->pipeline.elastic.mode, pipeline::Deformation::kNone);
  EXPECT_EQ(o->pipeline.roi.width, 30);
  EXPECT_EQ(o->pipeline.spacing.z_um, 10.0);
  EXPECT_FALSE(o->pipeline.prefilter);
  EXPECT_FALSE(o->elastic_global);

  const auto refused = [](ProcessArgs bad, const std::string& named) {
    const Result<ProcessOptions> r = process_options(bad);
    EXPECT_EQ(r.status().code(), ErrorCode::kInvalidArgument) << named;
    EXPECT_NE(r.status().message().find(named), std::string::npos) << r.status().message();
  };
  ProcessArgs base;
  base.options.input = "/in";
  base.options.output = "/out";
  ASSERT_TRUE(process_options(base).is_ok());
  // Each case: what is changed from the good arguments, and the text the error must name.
  const std::vector<std::pair<std::function<void(ProcessArgs&)>, std::string>> cases = {
      {[](ProcessArgs& b) { b.th2 = 0.5; }, "--th1, --th2 and --k"},  // the binary filter's limit with Otsu
      {[](ProcessArgs& b) { b.colour = "sepia"; }, "--colour"},
      {[](ProcessArgs& b) { b.motion = "wobbly"; }, "--motion"},
      {[](ProcessArgs& b) { b.elastic = "sometimes"; }, "--elastic 'sometimes'"},
      {[](ProcessArgs& b) { b.elastic = "global", b.deformation = "none"; }, "--elastic global needs the elastic stage"},
      {[](ProcessArgs& b) { b.roi = "1,2,3"; }, "--roi '1,2,3'"},
      {[](ProcessArgs& b) { b.options.pipeline.bin = 99; }, "--bin = 99"},
  };
  for (const auto& [change, named] : cases) {
    ProcessArgs b = base;
    change(b);
    refused(b, named);
  }
}

TEST(SimulateArguments, TheCommandLineIsCheckedByTheCommand) {
  SimulateArgs a;
  a.specimen = "walnut";
  a.disable = "noise, defects";
  Result<SimulateOptions> o = simulate_options(a);
  ASSERT_TRUE(o.is_ok()) << o.status().to_string();
  EXPECT_EQ(o->species, sim::Species::kWalnut);
  EXPECT_FALSE(o->disturbances.noise);
  EXPECT_FALSE(o->disturbances.defects);
  EXPECT_TRUE(o->disturbances.motion);
  a.clean = true;
  o = simulate_options(a);
  ASSERT_TRUE(o.is_ok());
  EXPECT_FALSE(o->disturbances.motion);
  EXPECT_FALSE(o->disturbances.distortion);
  a.specimen = "oak";
  EXPECT_NE(simulate_options(a).status().message().find("--specimen"), std::string::npos);
  a.specimen = "spruce";
  a.disable = "noise,glare";
  EXPECT_NE(simulate_options(a).status().message().find("'glare'"), std::string::npos);
}

}  // namespace
}  // namespace wood3d::cli
