// SPDX-License-Identifier: AGPL-3.0-or-later
#include "anatomy_input.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "wood3d/base/file_util.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/nrrd_spacing.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// masks/NNNN.png, as `wood3d process` names them.
std::string mask_name(long k) {
  char name[32];
  std::snprintf(name, sizeof name, "%04ld.png", k);
  return name;
}

Result<double> square_pixel(double x, double y, const std::string& where) {
  for (double v : {x, y})
    if (!std::isfinite(v) || v <= 0) return invalid_argument(where + ": pixel spacing " + number(v) + " um is not a positive number");
  if (std::fabs(x - y) > 1e-6 * std::max(x, y))
    return invalid_argument(where + ": pixel spacing x " + number(x) + " um != y " + number(y) +
                            " um; the measures need square pixels");
  return x;
}

// report.json's config.pixel_spacing_um {x, y}: the masks' pixel size (they
// are not binned).
Result<double> mask_pixel_size(const fs::path& report) {
  Result<std::string> text = read_file(report, 64u << 20);
  if (!text.is_ok()) return text.status().with_context(report.string() + " (needed for the pixel size)");
  const ordered_json j = ordered_json::parse(*text, nullptr, false);
  if (j.is_discarded()) return Status(ErrorCode::kCorrupt, report.string() + ": not JSON");
  const ordered_json* sp = nullptr;
  if (j.contains("config") && j["config"].is_object() && j["config"].contains("pixel_spacing_um"))
    sp = &j["config"]["pixel_spacing_um"];
  for (const char* axis : {"x", "y"})
    if (sp == nullptr || !sp->is_object() || !sp->contains(axis) || !(*sp)[axis].is_number())
      return Status(ErrorCode::kCorrupt, report.string() + ": key config.pixel_spacing_um." + axis +
                                             " is missing or not a number: no pixel size");
  return square_pixel((*sp)["x"].get<double>(), (*sp)["y"].get<double>(), report.string());
}

// masks/ must hold NNNN.png numbered 0 .. n-1 without holes.
Result<int> count_masks(const fs::path& masks) {
  std::error_code ec;
  if (!fs::is_directory(masks, ec)) return not_found(masks.string() + ": no masks folder (is the input a `wood3d process` output?)");
  std::vector<int> numbers;
  for (const fs::directory_entry& e : fs::directory_iterator(masks, ec)) {
    const std::string stem = e.path().stem().string();
    const bool digits = !stem.empty() && stem.size() <= 6 &&
                        std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (e.path().extension() != ".png" || !digits)
      return invalid_argument(e.path().string() + ": not a mask; masks/ holds NNNN.png only");
    numbers.push_back(std::stoi(stem));
  }
  if (ec) return errno_status("list", masks, ec.value());
  if (numbers.empty()) return not_found(masks.string() + ": no mask in it");
  std::sort(numbers.begin(), numbers.end());
  for (std::size_t i = 0; i < numbers.size(); ++i)
    if (numbers[i] != static_cast<int>(i)) {
      return invalid_argument((masks / mask_name(static_cast<long>(i))).string() + " is missing: the masks are numbered 0000 to " +
                              std::to_string(numbers.back()) + " with holes (" + std::to_string(numbers.size()) +
                              " files)");
    }
  return static_cast<int>(numbers.size());
}

// report.json's config.pixel_spacing_um.z (0 when absent: run_anatomy names it).
double section_spacing(const fs::path& report) {
  Result<std::string> text = read_file(report, 64u << 20);
  if (!text.is_ok()) return 0;
  const ordered_json j = ordered_json::parse(*text, nullptr, false);
  const ordered_json* z = nullptr;
  if (!j.is_discarded() && j.contains("config") && j["config"].is_object() && j["config"].contains("pixel_spacing_um") &&
      j["config"]["pixel_spacing_um"].is_object() && j["config"]["pixel_spacing_um"].contains("z"))
    z = &j["config"]["pixel_spacing_um"]["z"];
  return z != nullptr && z->is_number() ? z->get<double>() : 0;
}

// One section's PNG (masks/, coverage/) as CV_8UC1.
Result<cv::Mat> read_section_png(const fs::path& file) {
  Result<ImageU8> img = pipeline::read_image(file, 1);
  if (!img.is_ok()) return img.status();
  return pipeline::as_mat(*img).clone();
}

Result<pipeline::ImageSize> png_size(const fs::path& file) {
  Result<std::vector<pipeline::ImageSize>> sizes = pipeline::read_image_sizes(file);
  if (!sizes.is_ok()) return sizes.status();
  if (sizes->empty()) return Status(ErrorCode::kCorrupt, file.string() + ": no image in it");
  return sizes->front();
}

std::string size_text(const pipeline::ImageSize& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

// With a coverage folder, coverage/NNNN.png beside each of the n masks, of
// its mask's size (from the headers: before anything is measured). A file
// beyond the masks is left alone: the daemon writes a section's coverage
// before its mask, so a crash between the two leaves one, which the resumed
// session writes again with its mask.
Status check_coverage(const fs::path& dir, int n) {
  for (int k = 0; k < n; ++k) {
    const fs::path mask = dir / "masks" / mask_name(k), coverage = dir / "coverage" / mask_name(k);
    std::error_code ec;
    if (!fs::is_regular_file(coverage, ec))
      return invalid_argument(coverage.string() + " is missing: with a coverage folder every mask needs its coverage (" +
                              mask.string() + ")");
    Result<pipeline::ImageSize> c = png_size(coverage);
    if (!c.is_ok()) return c.status();
    Result<pipeline::ImageSize> m = png_size(mask);
    if (!m.is_ok()) return m.status();
    if (c->width != m->width || c->height != m->height)
      return invalid_argument(coverage.string() + ": " + size_text(*c) + ", its mask " + mask.string() + " is " +
                              size_text(*m));
  }
  return Status::ok();
}

// The masks folder as a stack: NNNN.png read one at a time, with its
// coverage/NNNN.png when the folder is there.
Result<Stack> mask_stack(const std::string& kind, const fs::path& dir, double pixel_um, double z_um, int n) {
  Stack s{kind, dir, pixel_um, z_um, n, kCoverageGuessed, {}, {}, {}};
  s.name = [](int k) { return mask_name(k); };
  s.load = [dir](int k) { return read_section_png(dir / "masks" / mask_name(k)); };
  std::error_code ec;
  if (!fs::is_directory(dir / "coverage", ec)) return s;
  WOOD3D_RETURN_IF_ERROR(check_coverage(dir, n));
  s.coverage = kCoverageFromPipeline;
  s.load_coverage = [dir](int k) { return read_section_png(dir / "coverage" / mask_name(k)); };
  return s;
}

// A daemon session's pipeline/ has no report.json: its volume.nrrd, built
// from the same masks, gives the pixel size and the section spacing (from
// the header; the masks are what is measured).
Result<std::pair<double, double>> volume_spacing(const fs::path& volume) {
  Result<pipeline::Spacing> sp = pipeline::read_nrrd_spacing(volume);
  if (!sp.is_ok()) return sp.status().with_context("the pixel size of the session's masks");
  Result<double> px = square_pixel(sp->x_um, sp->y_um, volume.string());
  if (!px.is_ok()) return px.status();
  return std::pair<double, double>(*px, sp->z_um);
}

Result<Stack> open_process_output(const fs::path& dir) {
  Result<int> n = count_masks(dir / "masks");
  if (!n.is_ok()) return n.status();
  std::error_code ec;
  if (!fs::exists(dir / "report.json", ec) && fs::is_regular_file(dir / "volume.nrrd", ec)) {
    Result<std::pair<double, double>> sp = volume_spacing(dir / "volume.nrrd");
    if (!sp.is_ok()) return sp.status();
    return mask_stack("daemon pipeline", dir, sp->first, sp->second, *n);
  }
  Result<double> px = mask_pixel_size(dir / "report.json");
  if (!px.is_ok()) return px.status();
  return mask_stack("process output", dir, *px, section_spacing(dir / "report.json"), *n);
}

Result<Stack> open_volume(const fs::path& file) {
  Result<pipeline::Volume> v = pipeline::read_nrrd(file);
  if (!v.is_ok()) return v.status();
  if (v->depth() == 0) return invalid_argument(file.string() + ": the volume has no slice");
  Result<double> px = square_pixel(v->spacing().x_um, v->spacing().y_um, file.string());
  if (!px.is_ok()) return px.status();
  auto volume = std::make_shared<pipeline::Volume>(std::move(*v));
  Stack s{"label volume", file, *px, volume->spacing().z_um, volume->depth(), kCoverageGuessed, {}, {}, {}};
  s.name = [](int k) { return "z=" + std::to_string(k); };
  s.load = [volume](int k) -> Result<cv::Mat> {
    const cv::Mat slice(volume->height(), volume->width(), CV_8U, const_cast<std::uint8_t*>(volume->slice(k).data()));
    return cv::Mat(slice != 0);
  };
  return s;
}

}  // namespace

Result<Stack> open_input(const fs::path& input) {
  std::error_code ec;
  if (fs::is_directory(input, ec)) return open_process_output(input);
  if (!fs::exists(input, ec)) return not_found(input.string() + ": no such file or directory");
  const std::string ext = input.extension().string();
  if (ext != ".nrrd" && ext != ".nhdr")
    return invalid_argument(input.string() + ": expected a `wood3d process` output directory or a .nrrd/.nhdr label volume");
  return open_volume(input);
}

}  // namespace wood3d::cli
