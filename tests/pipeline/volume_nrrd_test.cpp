// SPDX-License-Identifier: AGPL-3.0-or-later
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "wood3d/base/file_util.h"
#include "wood3d/pipeline/nrrd_spacing.h"
#include "wood3d/pipeline/volume.h"
#include "../support/temp_dir.h"

namespace wood3d::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) { return test_support::fresh_dir("nrrd", name); }

// A w x h mask whose wall pattern differs per slice: wall where (x + 2y + 3z) % 5 < 2.
cv::Mat pattern(int w, int h, int z, std::uint8_t wall = 255) {
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<std::uint8_t>(y, x) = (x + 2 * y + 3 * z) % 5 < 2 ? wall : 0;
  return m;
}

Volume small_volume(int w, int h, int d, Spacing s) {
  Volume v(w, h, s);
  for (int z = 0; z < d; ++z) EXPECT_TRUE(v.append(pattern(w, h, z)).is_ok());
  return v;
}

TEST(Volume, AppendStoresOneBitLabelsXFastest) {
  Volume v(5, 4, Spacing{});
  ASSERT_TRUE(v.append(pattern(5, 4, 0, 255)).is_ok());
  ASSERT_TRUE(v.append(pattern(5, 4, 1, 7)).is_ok());  // any non-zero is wall
  EXPECT_EQ(v.depth(), 2);
  EXPECT_EQ(v.bytes(), 40u);
  int walls = 0;
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 5; ++x) {
        const int want = (x + 2 * y + 3 * z) % 5 < 2 ? 1 : 0;
        ASSERT_EQ(v.at(x, y, z), want) << x << "," << y << "," << z;
        walls += want;
      }
  EXPECT_EQ(walls, 16);  // 8 of 20 per slice
  EXPECT_EQ(v.labels()[static_cast<std::size_t>(1 * 20 + 2 * 5 + 3)], v.at(3, 2, 1));
}

// A section cut but never imaged: the slice before it stands in for it, so
// the next slice lands at its own z.
TEST(Volume, RepeatLastCopiesTheSliceBeforeAndNeedsOne) {
  Volume v(5, 4, Spacing{});
  EXPECT_EQ(v.repeat_last().code(), ErrorCode::kFailedPrecondition);
  ASSERT_TRUE(v.append(pattern(5, 4, 0)).is_ok());
  ASSERT_TRUE(v.repeat_last().is_ok());
  ASSERT_TRUE(v.append(pattern(5, 4, 2)).is_ok());
  ASSERT_EQ(v.depth(), 3);
  EXPECT_EQ(v.slice(1), v.slice(0));
  EXPECT_NE(v.slice(2), v.slice(1));
  EXPECT_EQ(v.at(3, 1, 2), (3 + 2 * 1 + 3 * 2) % 5 < 2 ? 1 : 0);
}

TEST(Volume, AppendRejectsWrongSizeAndTypeAndTakesViews) {
  Volume v(5, 4, Spacing{});
  const Status size = v.append(pattern(6, 4, 0));
  EXPECT_EQ(size.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(size.message().find("6x4"), std::string::npos) << size.message();
  EXPECT_NE(size.message().find("5x4"), std::string::npos) << size.message();
  EXPECT_EQ(v.append(cv::Mat(4, 5, CV_8UC3, cv::Scalar::all(255))).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(v.append(cv::Mat(4, 5, CV_16UC1, cv::Scalar::all(255))).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(v.depth(), 0);
  EXPECT_EQ(v.bytes(), 0u);
  // A view into a bigger image (rows not contiguous).
  const cv::Mat big = pattern(9, 7, 0);
  ASSERT_TRUE(v.append(big(cv::Rect(2, 1, 5, 4))).is_ok());
  EXPECT_EQ(v.at(0, 0, 0), (2 + 2 * 1) % 5 < 2 ? 1 : 0);
  EXPECT_EQ(v.at(4, 3, 0), (6 + 2 * 4) % 5 < 2 ? 1 : 0);
  Volume empty(0, 4, Spacing{});
  EXPECT_EQ(empty.append(cv::Mat(4, 1, CV_8UC1)).code(), ErrorCode::kFailedPrecondition);
}

TEST(Nrrd, RoundTripKeepsEveryVoxelAndTheSpacingExactly) {
  const fs::path dir = fresh_dir("roundtrip");
  const Volume v = small_volume(37, 23, 6, Spacing{0.94, 0.47, 15.0});
  ASSERT_TRUE(write_nrrd(dir / "v.nrrd", v).is_ok());
  Result<Volume> r = read_nrrd(dir / "v.nrrd");
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->width(), 37);
  EXPECT_EQ(r->height(), 23);
  EXPECT_EQ(r->depth(), 6);
  EXPECT_EQ(r->spacing().x_um, 0.94);
  EXPECT_EQ(r->spacing().y_um, 0.47);
  EXPECT_EQ(r->spacing().z_um, 15.0);
  EXPECT_EQ(r->labels(), v.labels());
  // Only the file itself: the temporary of the atomic write is gone.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  fs::remove_all(dir);
}

TEST(Nrrd, HeaderHasTheFieldsOtherToolsReadAndProvenanceAsComments) {
  const fs::path dir = fresh_dir("header");
  const Volume v = small_volume(5, 4, 3, Spacing{0.94, 0.47, 15.0});
  NrrdProvenance p;
  p.fields = {{"threshold method", "otsu"}, {"note", "two\nlines"}};
  ASSERT_TRUE(write_nrrd(dir / "v.nrrd", v, p).is_ok());
  const std::string text = *read_file(dir / "v.nrrd");
  const std::size_t end = text.find("\n\n");
  ASSERT_NE(end, std::string::npos);
  const std::string header = text.substr(0, end + 2);
  EXPECT_EQ(text.size(), header.size() + 60) << "header, blank line, then exactly 5*4*3 raw bytes";
  EXPECT_EQ(header.rfind("NRRD0004\n", 0), 0u);
  for (const char* line : {"\ntype: uint8\n", "\ndimension: 3\n", "\nspace dimension: 3\n", "\nsizes: 5 4 3\n",
                           "\nspace directions: (0.94,0,0) (0,0.47,0) (0,0,15)\n",
                           "\nspace units: \"um\" \"um\" \"um\"\n", "\nspace origin: (0,0,0)\n",
                           "\nencoding: raw\n", "\nendian: little\n", "\n# threshold method: otsu\n",
                           "\n# note: two lines\n"})
    EXPECT_NE(header.find(line), std::string::npos) << "missing " << line << " in\n" << header;
  EXPECT_LT(header.find("# threshold method"), header.find("type:")) << "provenance comes before the fields";
  EXPECT_EQ(header.find("spacings:"), std::string::npos) << "spacings and space directions are exclusive";
  EXPECT_EQ(static_cast<unsigned char>(text[header.size()]), v.at(0, 0, 0));
  EXPECT_EQ(static_cast<unsigned char>(text.back()), v.at(4, 3, 2));
  fs::remove_all(dir);
}

// The header alone gives back the sizes, the spacing and the provenance
// write_nrrd wrote (the daemon's `cut_not_imaged` is read so by `wood3d anatomy`).
TEST(Nrrd, TheHeaderAloneGivesTheSizesSpacingAndProvenance) {
  const fs::path dir = fresh_dir("header-only");
  NrrdProvenance p;
  p.fields = {{"session", "S1"}, {"cut_not_imaged", "0000 0003 (each repeats the slice before it)"}};
  ASSERT_TRUE(write_nrrd(dir / "v.nrrd", small_volume(5, 4, 3, Spacing{0.94, 0.47, 15.0}), p).is_ok());
  const Result<NrrdHeader> h = read_nrrd_header(dir / "v.nrrd");
  ASSERT_TRUE(h.is_ok()) << h.status().to_string();
  EXPECT_EQ(h->width, 5);
  EXPECT_EQ(h->height, 4);
  EXPECT_EQ(h->depth, 3);
  EXPECT_DOUBLE_EQ(h->spacing.y_um, 0.47);
  EXPECT_DOUBLE_EQ(h->spacing.z_um, 15.0);
  ASSERT_NE(h->comment("cut_not_imaged"), nullptr);
  EXPECT_EQ(*h->comment("cut_not_imaged"), "0000 0003 (each repeats the slice before it)");
  EXPECT_EQ(*h->comment("session"), "S1");
  EXPECT_EQ(h->comment("cut not imaged"), nullptr);
  ASSERT_EQ(h->provenance.fields.size(), 3u) << "write_nrrd's own first comment, then the two";
  EXPECT_EQ(h->provenance.fields[0].first, "wood3d label volume");
  fs::remove_all(dir);
}

TEST(Nrrd, WritingAnEmptyVolumeOrBadSpacingFails) {
  const fs::path dir = fresh_dir("empty");
  const Status empty = write_nrrd(dir / "v.nrrd", Volume(5, 4, Spacing{}));
  EXPECT_EQ(empty.code(), ErrorCode::kFailedPrecondition);
  const Status spacing = write_nrrd(dir / "v.nrrd", small_volume(5, 4, 1, Spacing{0.5, 0, 15}));
  EXPECT_EQ(spacing.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(spacing.message().find("spacing"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "v.nrrd"));
  fs::remove_all(dir);
}

void write_text(const fs::path& p, const std::string& s) { ASSERT_TRUE(write_file_atomically(p, s).is_ok()); }

TEST(Nrrd, ReadsTheOlderSpacingsFieldUnitsCrlfAndSkips) {
  const fs::path dir = fresh_dir("old");
  std::string data(2 * 3 * 2, '\0');
  data[0] = 1, data[5] = 9, data[11] = 1;
  write_text(dir / "a.nrrd",
             "NRRD0001\r\n# made by hand\r\ncontent: test\r\ntype: unsigned char\r\ndimension: 3\r\n"
             "sizes: 2 3 2\r\nspacings: 0.5 0.25 0.015\r\nunits: \"um\" \"um\" \"mm\"\r\nencoding: raw\r\n"
             "my key:=my value\r\n\r\n" + data);
  Result<Volume> a = read_nrrd(dir / "a.nrrd");
  ASSERT_TRUE(a.is_ok()) << a.status().to_string();
  EXPECT_EQ(a->width(), 2);
  EXPECT_EQ(a->height(), 3);
  EXPECT_EQ(a->depth(), 2);
  EXPECT_DOUBLE_EQ(a->spacing().x_um, 0.5);
  EXPECT_DOUBLE_EQ(a->spacing().y_um, 0.25);
  EXPECT_DOUBLE_EQ(a->spacing().z_um, 15.0);  // 0.015 mm
  EXPECT_EQ(a->at(0, 0, 0), 1);
  EXPECT_EQ(a->at(1, 2, 0), 1) << "9 is wall, stored as 1";
  EXPECT_EQ(a->at(1, 2, 1), 1);
  EXPECT_EQ(a->at(1, 0, 0), 0);

  write_text(dir / "b.nrrd",
             "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 3 2\nspace: left-posterior-superior\n"
             "space directions: (0, 0.5, 0) (0.25,0,0) (0,0,2)\nencoding: raw\nline skip: 1\nbyte skip: 3\n\n"
             "junk line\nXYZ" + data);
  Result<Volume> b = read_nrrd(dir / "b.nrrd");
  ASSERT_TRUE(b.is_ok()) << b.status().to_string();
  EXPECT_DOUBLE_EQ(b->spacing().x_um, 0.5) << "length of the axis vector, no units: um";
  EXPECT_DOUBLE_EQ(b->spacing().y_um, 0.25);
  EXPECT_DOUBLE_EQ(b->spacing().z_um, 2.0);
  EXPECT_EQ(b->at(1, 2, 0), 1);

  write_text(dir / "c.nrrd",
             "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 3 2\nspacings: 1 1 1\nencoding: raw\nbyte skip: -1\n\n"
             "some preamble" + data);
  Result<Volume> c = read_nrrd(dir / "c.nrrd");
  ASSERT_TRUE(c.is_ok()) << c.status().to_string();
  EXPECT_EQ(c->labels(), a->labels());
  fs::remove_all(dir);
}

// Each broken file gives kCorrupt, names the file and says what is wrong.
struct BadCase {
  const char* name;
  std::string contents;
  const char* expect;  // part of the message
};

TEST(Nrrd, BadFilesNameTheFileAndTheProblem) {
  const fs::path dir = fresh_dir("bad");
  const std::string ok_fields = "type: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 1\nencoding: raw\n";
  const std::string eight(8, '\1');
  const std::vector<BadCase> cases = {
      {"magic", "P5\n2 2\n255\n" + eight, "not a NRRD file"},
      {"magic9", "NRRD0009\n" + ok_fields + "\n" + eight, "magic NRRD0001 to NRRD0005"},
      {"gzip", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 1\nencoding: gzip\n\n" + eight,
       "the gzip data is damaged"},
      {"encoding", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 1\nencoding: hex\n\n" + eight,
       "field 'encoding': expected raw, gzip or bzip2"},
      {"type", "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 1\nencoding: raw\n\n" + eight,
       "field 'type': expected a label type: uint8, int8, uint16 or int16, got 'float'"},
      {"dimension", "NRRD0004\ntype: uint8\ndimension: 2\nsizes: 2 2\nspacings: 1 1\nencoding: raw\n\n" + eight,
       "field 'dimension': only 3 is supported"},
      {"sizes", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 x 2\nspacings: 1 1 1\nencoding: raw\n\n" + eight,
       "field 'sizes': expected positive integers, got '2 x 2'"},
      {"sizecount", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2\nspacings: 1 1 1\nencoding: raw\n\n" + eight,
       "field 'sizes': expected 3 sizes"},
      {"nosizes", "NRRD0004\ntype: uint8\ndimension: 3\nspacings: 1 1 1\nencoding: raw\n\n" + eight,
       "field 'sizes'"},
      {"truncated", "NRRD0004\n" + ok_fields + "\n" + eight.substr(0, 5), "data is truncated: 5 bytes of data, but sizes 2 2 2 of uint8 need 8"},
      {"trailing", "NRRD0004\n" + ok_fields + "\n" + eight + "xx", "10 bytes of data, but sizes 2 2 2 of uint8 need 8 (wrong sizes or trailing data)"},
      {"noblank", "NRRD0004\n" + ok_fields, "no empty line before the data"},
      {"nospacing", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" + eight,
       "no voxel spacing"},
      {"zerospacing", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 0 1\nencoding: raw\n\n" + eight,
       "field 'spacings': axis 1 has no positive finite spacing"},
      {"directions",
       "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspace directions: (1,0,0) (0,1\nencoding: raw\n\n" + eight,
       "field 'space directions': expected vectors"},
      {"units",
       "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 1\nunits: \"um\" \"um\" \"parsec\"\n"
       "encoding: raw\n\n" + eight,
       "got 'parsec'"},
      {"detached",
       "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 1\nencoding: raw\ndata file: LIST\n\n",
       "lists and patterns of files are not read"},
      {"garbage", "NRRD0004\n" + ok_fields + "what is this\n\n" + eight, "'what is this' is neither a field"},
  };
  for (const BadCase& c : cases) {
    const fs::path p = dir / (std::string(c.name) + ".nrrd");
    write_text(p, c.contents);
    Result<Volume> r = read_nrrd(p);
    ASSERT_FALSE(r.is_ok()) << c.name;
    EXPECT_EQ(r.status().code(), ErrorCode::kCorrupt) << c.name;
    EXPECT_NE(r.status().message().find(p.string()), std::string::npos) << c.name << ": " << r.status().message();
    EXPECT_NE(r.status().message().find(c.expect), std::string::npos) << c.name << ": " << r.status().message();
  }
  const Result<Volume> missing = read_nrrd(dir / "missing.nrrd");
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(missing.status().message().find("missing.nrrd"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wood3d::pipeline
