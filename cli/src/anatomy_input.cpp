// SPDX-License-Identifier: AGPL-3.0-or-later
#include "anatomy_input.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string_view>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "wood3d/acquisition/session_store.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/text.h"
#include "wood3d/pipeline/image_io.h"
#include "wood3d/pipeline/nrrd_spacing.h"
#include "wood3d/pipeline/volume.h"

namespace wood3d::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

// NNNN, as `wood3d process` and wood3dd number the sections.
std::string stem_of(int k) { return acquisition::SessionStore::section_stem(k); }

std::string mask_name(int k) { return stem_of(k) + ".png"; }  // masks/NNNN.png

Result<double> square_pixel(double x, double y, const std::string& where) {
  for (double v : {x, y})
    if (!std::isfinite(v) || v <= 0) return invalid_argument(where + ": pixel spacing " + format_number(v) + " um is not a positive number");
  if (std::fabs(x - y) > 1e-6 * std::max(x, y))
    return invalid_argument(where + ": pixel spacing x " + format_number(x) + " um != y " + format_number(y) +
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

// The numbers NNNN of masks/NNNN.png, ascending (at least one).
Result<std::vector<int>> list_masks(const fs::path& masks) {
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
  return numbers;
}

// Where the masks sit in the stack: section k is NNNN = first + k, not
// imaged where imaged[k] is false.
struct Numbering {
  int first = 0, count = 0;
  std::vector<bool> imaged;
};

// The masks numbered 0000 .. last with no hole but the `declared` ones
// (the daemon's cuts not imaged; `source` declares them), each of which
// must be a hole below the last mask. The stack starts at the first mask.
Result<Numbering> check_numbering(const fs::path& masks, const std::vector<int>& numbers, const std::vector<int>& declared,
                                  const std::string& source) {
  const int last = numbers.back();
  for (int d : declared)
    if (d > last || std::binary_search(numbers.begin(), numbers.end(), d))
      return invalid_argument(source + ": cut_not_imaged names " + stem_of(d) + ", but " +
                              (d > last ? "the last mask is " + mask_name(last) + " (a cut not imaged is declared only before an image)"
                                        : (masks / mask_name(d)).string() + " is there"));
  std::vector<bool> present(static_cast<std::size_t>(last) + 1, false);
  for (int n : numbers) present[static_cast<std::size_t>(n)] = true;
  for (int i = 0; i <= last; ++i)
    if (!present[static_cast<std::size_t>(i)] && std::find(declared.begin(), declared.end(), i) == declared.end()) {
      std::string also;
      if (!declared.empty()) {
        also = "; " + source + " declares only";
        for (int d : declared) also += " " + stem_of(d);
        also += " not imaged";
      }
      return invalid_argument((masks / mask_name(i)).string() + " is missing: the masks are numbered 0000 to " +
                              stem_of(last) + " with holes (" + std::to_string(numbers.size()) + " files)" + also);
    }
  Numbering n;
  n.first = numbers.front(), n.count = last - n.first + 1;
  if (static_cast<int>(numbers.size()) < n.count)
    for (int i = n.first; i <= last; ++i) n.imaged.push_back(present[static_cast<std::size_t>(i)]);
  return n;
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

// With a coverage folder, coverage/NNNN.png beside each mask, of its mask's
// size (from the headers: before anything is measured). A file beyond the
// masks is left alone: the daemon writes a section's coverage before its
// mask, so a crash between the two leaves one, which the resumed session
// writes again with its mask.
Status check_coverage(const fs::path& dir, const Numbering& n) {
  for (int k = 0; k < n.count; ++k) {
    if (!n.imaged.empty() && !n.imaged[static_cast<std::size_t>(k)]) continue;
    const fs::path mask = dir / "masks" / mask_name(n.first + k), coverage = dir / "coverage" / mask_name(n.first + k);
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
Result<Stack> mask_stack(const std::string& kind, const fs::path& dir, double pixel_um, double z_um, const Numbering& n) {
  Stack s{kind, dir, pixel_um, z_um, n.count, kCoverageGuessed, {}, {}, {}, n.imaged, {}};
  const int first = n.first;
  s.name = [first, imaged = n.imaged](int k) {
    const bool gap = !imaged.empty() && !imaged[static_cast<std::size_t>(k)];
    return gap ? stem_of(first + k) + " (not imaged)" : mask_name(first + k);
  };
  s.load = [dir, first](int k) { return read_section_png(dir / "masks" / mask_name(first + k)); };
  std::error_code ec;
  if (!fs::is_directory(dir / "coverage", ec)) return s;
  WOOD3D_RETURN_IF_ERROR(check_coverage(dir, n));
  s.coverage = kCoverageFromPipeline;
  s.load_coverage = [dir, first](int k) { return read_section_png(dir / "coverage" / mask_name(first + k)); };
  return s;
}

// The sections volume.nrrd's header comment `cut_not_imaged` names:
// "0003 0007 (each repeats the slice before it; none before the first
// image)", the numbers before the parenthesis; none without the comment.
Result<std::vector<int>> declared_not_imaged(const fs::path& volume, const pipeline::NrrdHeader& h) {
  std::vector<int> out;
  const std::string* text = h.comment("cut_not_imaged");
  if (text == nullptr) return out;
  for (std::string_view field : split(std::string_view(*text).substr(0, text->find('(')), ' ')) {
    if (field.empty()) continue;
    const bool digits = field.size() <= 6 && std::all_of(field.begin(), field.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (!digits)
      return Status(ErrorCode::kCorrupt, volume.string() + ": comment cut_not_imaged '" + *text +
                                             "': expected section numbers (0003 0007 ...)");
    out.push_back(std::stoi(std::string(field)));
  }
  return out;
}

// A daemon session's pipeline/ has no report.json: its volume.nrrd, built
// from the same masks, gives the pixel size, the section spacing and the
// cuts not imaged (from the header; the masks are what is measured). Its
// depth must be the stack's: one slice from the first mask to the last.
Result<Stack> open_daemon_pipeline(const fs::path& dir, const std::vector<int>& numbers) {
  const fs::path volume = dir / "volume.nrrd";
  Result<pipeline::NrrdHeader> h = pipeline::read_nrrd_header(volume);
  if (!h.is_ok()) return h.status().with_context("the header of the session's volume (pixel size, section spacing, cuts not imaged)");
  Result<double> px = square_pixel(h->spacing.x_um, h->spacing.y_um, volume.string());
  if (!px.is_ok()) return px.status();
  Result<std::vector<int>> declared = declared_not_imaged(volume, *h);
  if (!declared.is_ok()) return declared.status();
  Result<Numbering> n = check_numbering(dir / "masks", numbers, *declared, volume.string());
  if (!n.is_ok()) return n.status();
  if (h->depth != n->count)
    return invalid_argument(volume.string() + ": " + std::to_string(h->depth) + " slices, but the masks " +
                            mask_name(n->first) + " to " + mask_name(numbers.back()) + " make a stack of " +
                            std::to_string(n->count) + " (is it this session's volume?)");
  Result<Stack> s = mask_stack("daemon pipeline", dir, *px, h->spacing.z_um, *n);
  if (!s.is_ok()) return s.status();
  for (int d : *declared) s->not_imaged.push_back(stem_of(d));
  return s;
}

Result<Stack> open_process_output(const fs::path& dir) {
  Result<std::vector<int>> numbers = list_masks(dir / "masks");
  if (!numbers.is_ok()) return numbers.status();
  std::error_code ec;
  if (!fs::exists(dir / "report.json", ec) && fs::is_regular_file(dir / "volume.nrrd", ec))
    return open_daemon_pipeline(dir, *numbers);
  Result<Numbering> n = check_numbering(dir / "masks", *numbers, {}, "");
  if (!n.is_ok()) return n.status();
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
  Stack s{"label volume", file, *px, volume->spacing().z_um, volume->depth(), kCoverageGuessed, {}, {}, {}, {}, {}};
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
