// SPDX-License-Identifier: AGPL-3.0-or-later
// The NRRD files other tools write: gzip (3D Slicer's default) and bzip2
// data, detached .nhdr headers, 16-bit and signed labels with a choice of
// which values are wall, rotated `space directions` in mm; and sizes checked
// against the memory limit before anything is allocated.
#include <bzlib.h>
#include <zlib.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "wood3d/base/file_util.h"
#include "wood3d/pipeline/volume.h"
#include "../support/temp_dir.h"

namespace wood3d::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) { return test_support::fresh_dir("nrrdr", name); }

void write_text(const fs::path& p, const std::string& s) { ASSERT_TRUE(write_file_atomically(p, s).is_ok()); }

// 4 x 3 x 2 voxels, value (x + y + z) % 3 (so 0, 1 and 2 occur).
std::string voxels() {
  std::string v;
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x) v += static_cast<char>((x + y + z) % 3);
  return v;
}

std::string gzip(const std::string& data) {
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&zs, data.size()) + 32, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  EXPECT_EQ(static_cast<unsigned char>(out[0]), 0x1f);  // a gzip member, as Slicer writes
  return out;
}

std::string bzip2(const std::string& data) {
  std::string out(data.size() * 2 + 600, '\0');
  unsigned int n = static_cast<unsigned int>(out.size());
  EXPECT_EQ(BZ2_bzBuffToBuffCompress(out.data(), &n, const_cast<char*>(data.data()), static_cast<unsigned int>(data.size()), 9, 0, 0), BZ_OK);
  out.resize(n);
  return out;
}

const std::string kFields = "type: uint8\ndimension: 3\nsizes: 4 3 2\nspacings: 0.5 0.5 15\n";

void expect_pattern(const Result<Volume>& v, int nonzero_is = 1) {
  ASSERT_TRUE(v.is_ok()) << v.status().to_string();
  ASSERT_EQ(v->width(), 4);
  ASSERT_EQ(v->height(), 3);
  ASSERT_EQ(v->depth(), 2);
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x) ASSERT_EQ(v->at(x, y, z), (x + y + z) % 3 != 0 ? nonzero_is : 0) << x << y << z;
}

TEST(NrrdReader, GzipAndBzip2DataReadAsRaw) {
  const fs::path dir = fresh_dir("codecs");
  write_text(dir / "g.nrrd", "NRRD0004\n" + kFields + "encoding: gzip\n\n" + gzip(voxels()));
  write_text(dir / "b.nrrd", "NRRD0005\n" + kFields + "encoding: bzip2\n\n" + bzip2(voxels()));
  NrrdInfo info;
  expect_pattern(read_nrrd(dir / "g.nrrd", {}, &info));
  EXPECT_EQ(info.encoding, "gzip");
  EXPECT_EQ(info.distinct_values, 3u);
  EXPECT_EQ(info.values, (std::vector<long long>{0, 1, 2}));
  expect_pattern(read_nrrd(dir / "b.nrrd"));
  // A stream holding more than the sizes say is refused, not cut short.
  write_text(dir / "long.nrrd", "NRRD0004\n" + kFields + "encoding: gzip\n\n" + gzip(voxels() + "extra"));
  const Result<Volume> longer = read_nrrd(dir / "long.nrrd");
  ASSERT_FALSE(longer.is_ok());
  EXPECT_NE(longer.status().message().find("holds more than sizes 4 3 2 need"), std::string::npos) << longer.status().message();
  write_text(dir / "short.nrrd", "NRRD0004\n" + kFields + "encoding: bzip2\n\n" + bzip2(voxels().substr(0, 10)));
  EXPECT_EQ(read_nrrd(dir / "short.nrrd").status().code(), ErrorCode::kCorrupt);
  fs::remove_all(dir);
}

TEST(NrrdReader, DetachedHeaderReadsItsDataFile) {
  const fs::path dir = fresh_dir("nhdr");
  fs::create_directories(dir / "data");
  write_text(dir / "data" / "v.raw", voxels());
  write_text(dir / "v.nhdr", "NRRD0004\n" + kFields + "encoding: raw\ndata file: data/v.raw\n");
  NrrdInfo info;
  expect_pattern(read_nrrd(dir / "v.nhdr", {}, &info));
  EXPECT_TRUE(info.detached);
  write_text(dir / "data" / "v.raw.gz", gzip(voxels()));
  write_text(dir / "z.nhdr", "NRRD0004\n" + kFields + "encoding: gzip\ndata file: data/v.raw.gz\n\n");
  expect_pattern(read_nrrd(dir / "z.nhdr"));
  // line skip in the data file, before the data.
  write_text(dir / "data" / "s.raw", "a text line\nanother\n" + voxels());
  write_text(dir / "s.nhdr", "NRRD0004\n" + kFields + "encoding: raw\nline skip: 2\ndata file: data/s.raw\n");
  expect_pattern(read_nrrd(dir / "s.nhdr"));
  write_text(dir / "m.nhdr", "NRRD0004\n" + kFields + "encoding: raw\ndata file: data/none.raw\n");
  const Result<Volume> missing = read_nrrd(dir / "m.nhdr");
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_NE(missing.status().message().find("m.nhdr: field 'data file'"), std::string::npos) << missing.status().message();
  fs::remove_all(dir);
}

TEST(NrrdReader, SixteenBitLabelsAndTheWallValues) {
  const fs::path dir = fresh_dir("labels");
  // uint16 big endian: 0, 1, 7 and 300 in turn; int16 little endian with -2.
  std::string be16, le16;
  const int values[] = {0, 1, 7, 300};
  for (int i = 0; i < 24; ++i) {
    const int v = values[i % 4];
    be16 += static_cast<char>(v >> 8), be16 += static_cast<char>(v & 255);
    const int s = i % 4 == 3 ? -2 : values[i % 4];
    le16 += static_cast<char>(s & 255), le16 += static_cast<char>((s >> 8) & 255);
  }
  const std::string fields = "dimension: 3\nsizes: 4 3 2\nspacings: 1 1 1\nencoding: raw\n";
  write_text(dir / "u.nrrd", "NRRD0004\ntype: uint16\nendian: big\n" + fields + "\n" + be16);
  write_text(dir / "s.nrrd", "NRRD0004\ntype: short\nendian: little\n" + fields + "\n" + le16);
  NrrdInfo info;
  Result<Volume> u = read_nrrd(dir / "u.nrrd", {}, &info);
  ASSERT_TRUE(u.is_ok()) << u.status().to_string();
  EXPECT_EQ(info.values, (std::vector<long long>{0, 1, 7, 300}));
  int wall = 0;
  for (std::uint8_t x : u->labels()) wall += x;
  EXPECT_EQ(wall, 18);  // every nonzero value
  Result<Volume> only7 = read_nrrd(dir / "u.nrrd", {UINT64_MAX, {7}});
  ASSERT_TRUE(only7.is_ok());
  for (int i = 0; i < 24; ++i) EXPECT_EQ(only7->labels()[static_cast<std::size_t>(i)], i % 4 == 2 ? 1 : 0) << i;
  Result<Volume> s = read_nrrd(dir / "s.nrrd", {UINT64_MAX, {-2, 1}}, &info);
  ASSERT_TRUE(s.is_ok()) << s.status().to_string();
  EXPECT_EQ(info.values, (std::vector<long long>{-2, 0, 1, 7}));
  for (int i = 0; i < 24; ++i) EXPECT_EQ(s->labels()[static_cast<std::size_t>(i)], i % 4 == 1 || i % 4 == 3 ? 1 : 0) << i;
  fs::remove_all(dir);
}

TEST(NrrdReader, SlicerRotatedDirectionsInMillimetres) {
  const fs::path dir = fresh_dir("slicer");
  write_text(dir / "seg.nrrd",
             "NRRD0004\n# Complete NRRD file format specification at:\ntype: unsigned char\ndimension: 3\n"
             "space: left-posterior-superior\nsizes: 4 3 2\n"
             "space directions: (0,0.0005,0) (-0.0005,0,0) (0,0,0.015)\nkinds: domain domain domain\n"
             "encoding: gzip\nspace units: \"mm\" \"mm\" \"mm\"\nspace origin: (-1.5,2,0)\nSegment0_ID:=Segment_1\n\n" +
                 gzip(voxels()));
  Result<Volume> v = read_nrrd(dir / "seg.nrrd");
  expect_pattern(v);
  EXPECT_NEAR(v->spacing().x_um, 0.5, 1e-9);
  EXPECT_NEAR(v->spacing().y_um, 0.5, 1e-9);
  EXPECT_NEAR(v->spacing().z_um, 15.0, 1e-9);
  fs::remove_all(dir);
}

// A 100-byte file may declare a terabyte of voxels: refused from its header.
TEST(NrrdReader, SizesBeyondTheMemoryLimitAreRefusedBeforeReading) {
  const fs::path dir = fresh_dir("limit");
  write_text(dir / "huge.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 100000 100000 100000\nspacings: 1 1 1\n"
                                "encoding: gzip\n\n" + gzip(voxels()));
  const Result<Volume> r = read_nrrd(dir / "huge.nrrd", {std::uint64_t{1} << 30, {}});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kUnavailable);
  EXPECT_NE(r.status().message().find("more than the limit of 1.0"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("--max-memory"), std::string::npos) << r.status().message();
  const Result<Volume> zero = read_nrrd("/dev/zero");
  EXPECT_EQ(zero.status().code(), ErrorCode::kInvalidArgument);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wood3d::pipeline
