// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/cli/input_listing.h"

#include <algorithm>
#include <array>
#include <string>

namespace wood3d::cli {
namespace fs = std::filesystem;

namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }
char fold(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

}  // namespace

bool natural_less(std::string_view a, std::string_view b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (is_digit(a[i]) && is_digit(b[j])) {
      while (i < a.size() && a[i] == '0') ++i;  // 007 == 7
      while (j < b.size() && b[j] == '0') ++j;
      const std::size_t ia = i, jb = j;
      while (i < a.size() && is_digit(a[i])) ++i;
      while (j < b.size() && is_digit(b[j])) ++j;
      // More significant digits is a larger number; equal lengths compare digit by digit.
      if (i - ia != j - jb) return i - ia < j - jb;
      const int c = a.substr(ia, i - ia).compare(b.substr(jb, j - jb));
      if (c != 0) return c < 0;
      continue;
    }
    const char ca = fold(a[i]), cb = fold(b[j]);
    if (ca != cb) return ca < cb;
    ++i, ++j;
  }
  const std::size_t rest_a = a.size() - i, rest_b = b.size() - j;
  if (rest_a != rest_b) return rest_a < rest_b;  // a prefix comes first
  return a < b;                                  // "07" vs "7", "A" vs "a": byte order decides
}

bool is_section_image_name(std::string_view name) {
  if (name.empty() || name.front() == '.') return false;
  const std::size_t dot = name.rfind('.');
  if (dot == std::string_view::npos) return false;
  std::string ext(name.substr(dot + 1));
  for (char& c : ext) c = fold(c);
  static constexpr std::array<std::string_view, 6> kExtensions = {"png", "tif", "tiff", "jpg", "jpeg", "bmp"};
  return std::find(kExtensions.begin(), kExtensions.end(), ext) != kExtensions.end();
}

Result<std::vector<fs::path>> list_section_images(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return not_found(dir.string() + ": no such directory");
  if (!fs::is_directory(dir, ec)) return invalid_argument(dir.string() + ": not a directory");
  std::vector<fs::path> files;
  fs::directory_iterator it(dir, ec);
  if (ec) return io_error(dir.string() + ": cannot list: " + ec.message());
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) return io_error(dir.string() + ": cannot list: " + ec.message());
    const std::string name = it->path().filename().string();
    if (!is_section_image_name(name)) continue;
    if (!fs::is_regular_file(it->path(), ec)) continue;  // a directory called x.png, a dangling link
    files.push_back(it->path());
  }
  if (ec) return io_error(dir.string() + ": cannot list: " + ec.message());
  if (files.empty())
    return not_found(dir.string() + ": no section images in it (looked for .png, .tif, .tiff, .jpg, .jpeg, .bmp)");
  std::sort(files.begin(), files.end(), [](const fs::path& x, const fs::path& y) {
    return natural_less(x.filename().string(), y.filename().string());
  });
  return files;
}

}  // namespace wood3d::cli
