// SPDX-License-Identifier: AGPL-3.0-or-later
// The exporters from the inside: what each file says, what the streaming
// writer does with blocks and failures, and that nothing half-written is
// ever left under a final name. The independent readers (meshio, gmsh,
// ccx) are in export_readers.sh.

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <sstream>

#include "mesh_fixtures.h"
#include "wood3d/base/file_util.h"
#include "wood3d/base/file_util.h"
#include "wood3d/mesh/export.h"
#include "wood3d/mesh/inp_reader.h"

namespace wood3d::mesh {
namespace {
namespace fs = std::filesystem;
using testing::hex_block;
using testing::tet10_block;
using testing::tet_block;
using testing::tied_hexes;

class ExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("wood3d_export_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string read(const fs::path& p) {
    auto r = read_file(p);
    EXPECT_TRUE(r.is_ok()) << r.status().to_string();
    return r.is_ok() ? *r : std::string();
  }
  // Everything in the directory, so that a test sees stray temporaries.
  std::vector<std::string> listing() {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  static std::size_t count(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (auto i = text.find(what); i != std::string::npos; i = text.find(what, i + 1)) ++n;
    return n;
  }
  // Data lines between a keyword line starting with `keyword` and the next keyword.
  static std::vector<std::string> inp_block(const std::string& text, const std::string& keyword) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    std::string line;
    bool inside = false;
    while (std::getline(in, line)) {
      if (line.rfind("**", 0) == 0) continue;
      if (line.rfind("*", 0) == 0) {
        inside = line.rfind(keyword, 0) == 0;
        continue;
      }
      if (inside) lines.push_back(line);
    }
    return lines;
  }

  fs::path dir_;
};

TEST_F(ExportTest, FormatNamesRoundTrip) {
  for (Format f : {Format::kInp, Format::kCdb, Format::kMsh, Format::kVtu}) {
    auto parsed = parse_format(format_name(f));
    ASSERT_TRUE(parsed.is_ok());
    EXPECT_EQ(*parsed, f);
  }
  auto bad = parse_format("stl");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("stl"), std::string::npos);
}

TEST_F(ExportTest, InpHasNodesElementsSetsUnitsAndProvenance) {
  Mesh m = hex_block();
  m.provenance.add("threshold", "otsu 117");
  ASSERT_TRUE(write_mesh(m, Format::kInp, dir_ / "m.inp"));
  const std::string text = read(dir_ / "m.inp");
  EXPECT_EQ(text.rfind("*HEADING\n", 0), 0u);
  EXPECT_NE(text.find("units: length mm, stress MPa, force N"), std::string::npos);
  EXPECT_NE(text.find("** threshold: otsu 117\n"), std::string::npos);
  const auto nodes = inp_block(text, "*NODE");
  ASSERT_EQ(nodes.size(), 27u);
  EXPECT_EQ(nodes[13], "14, 0.5, 0.5, 0.5");  // the centre node, shortest exact text
  const auto elements = inp_block(text, "*ELEMENT, TYPE=C3D8");
  ASSERT_EQ(elements.size(), 8u);
  EXPECT_EQ(elements[0], "1, 1, 2, 5, 4, 10, 11, 14, 13");
  EXPECT_EQ(inp_block(text, "*ELSET, ELSET=WALL, GENERATE"), std::vector<std::string>{"1, 4, 1"});
  EXPECT_EQ(inp_block(text, "*ELSET, ELSET=LUMEN, GENERATE"), std::vector<std::string>{"5, 8, 1"});
  EXPECT_EQ(inp_block(text, "*ELSET, ELSET=EALL, GENERATE"), std::vector<std::string>{"1, 8, 1"});
  EXPECT_EQ(inp_block(text, "*NSET, NSET=NALL, GENERATE"), std::vector<std::string>{"1, 27, 1"});
  EXPECT_EQ(count(text, "*ORIENTATION"), 0u);
  EXPECT_EQ(count(text, "*EQUATION"), 0u);
  EXPECT_EQ(listing(), std::vector<std::string>{"m.inp"});
}

TEST_F(ExportTest, CoordinatesAreWrittenToNineDecimals) {
  Mesh m = hex_block();
  m.nodes[0] = {-0.00047, 0.01 * 249, 1e-12};  // 0.01 * 249 is 2.4899999999999998 as a double
  m.nodes[1] = {123456.123456789, -7.0000000004, 0.5};
  m.nodes[2] = {0.05, 1.000000001, 5e-10};  // the last rounds half away from zero
  ASSERT_TRUE(write_mesh(m, Format::kInp, dir_ / "c.inp"));
  const auto nodes = inp_block(read(dir_ / "c.inp"), "*NODE");
  EXPECT_EQ(nodes[0], "1, -0.00047, 2.49, 0");
  EXPECT_EQ(nodes[1], "2, 123456.123456789, -7, 0.5");
  EXPECT_EQ(nodes[2], "3, 0.05, 1.000000001, 0.000000001");
  ASSERT_TRUE(write_mesh(m, Format::kVtu, dir_ / "c.vtu"));
  EXPECT_NE(read(dir_ / "c.vtu").find("\n-0.00047 2.49 0\n"), std::string::npos);
}

TEST_F(ExportTest, InpElementTypesAndC3D8I) {
  ExportOptions c3d8i;
  c3d8i.incompatible_modes = true;
  ASSERT_TRUE(write_mesh(hex_block(), Format::kInp, dir_ / "i.inp", c3d8i));
  EXPECT_EQ(inp_block(read(dir_ / "i.inp"), "*ELEMENT, TYPE=C3D8I").size(), 8u);
  ASSERT_TRUE(write_mesh(tet_block(), Format::kInp, dir_ / "t.inp"));
  EXPECT_EQ(inp_block(read(dir_ / "t.inp"), "*ELEMENT, TYPE=C3D4").size(), 48u);
  ASSERT_TRUE(write_mesh(tet10_block(), Format::kInp, dir_ / "q.inp"));
  const auto tets = inp_block(read(dir_ / "q.inp"), "*ELEMENT, TYPE=C3D10");
  ASSERT_EQ(tets.size(), 48u);
  EXPECT_EQ(std::count(tets[0].begin(), tets[0].end(), ','), 10);  // id + 10 nodes on one line
}

TEST_F(ExportTest, InpTiesAreThreeEquationsEachAndOrientationIsNamed) {
  Mesh m = tied_hexes();
  m.orientation.enabled = true;
  m.orientation.radial = {0, 1, 0};
  m.orientation.tangential = {-1, 0, 0};
  ASSERT_TRUE(write_mesh(m, Format::kInp, dir_ / "t.inp"));
  const std::string text = read(dir_ / "t.inp");
  EXPECT_EQ(count(text, "*EQUATION\n"), 3 * m.ties.size());
  // The face-centre tie: 5 terms, 4 on the first line, 1 on the next.
  const NodeId centre = m.ties.back().dependent;
  const std::string first = "5\n" + std::to_string(centre) + ", 2, 1., 5, 2, -0.25, 6, 2, -0.25, 7, 2, -0.25\n8, 2, -0.25\n";
  EXPECT_NE(text.find(first), std::string::npos) << text;
  EXPECT_NE(text.find("3\n" + std::to_string(m.ties[0].dependent) + ", 1, 1., 5, 1, -0.5, 6, 1, -0.5\n"),
            std::string::npos);
  EXPECT_NE(text.find("*ORIENTATION, NAME=ORI_WOOD, SYSTEM=RECTANGULAR\n0, 1, 0, -1, 0, 0\n"), std::string::npos);
}

TEST_F(ExportTest, CdbBlocksInFixedColumns) {
  ASSERT_TRUE(write_mesh(tet10_block(), Format::kCdb, dir_ / "q.cdb"));
  const std::string text = read(dir_ / "q.cdb");
  EXPECT_NE(text.find("ET,2,187\n"), std::string::npos);
  EXPECT_NE(text.find("NBLOCK,6,SOLID,      125,      125\n(3i9,6e21.13e3)\n"), std::string::npos);
  // Node 2 is (0.5, 0, 0).
  EXPECT_NE(text.find("\n        2        0        0 5.0000000000000E-001 0.0000000000000E+000 "
                      "0.0000000000000E+000\n"),
            std::string::npos);
  EXPECT_NE(text.find("N,R5.3,LOC,       -1,\n"), std::string::npos);
  EXPECT_NE(text.find("EBLOCK,19,SOLID,       48,       48\n(19i9)\n"), std::string::npos);
  // 10-node elements take two lines: 19 fields, then 2.
  const auto eblock = text.find("(19i9)\n") + 7;
  const std::string line1 = text.substr(eblock, 19 * 9);
  EXPECT_EQ(text[eblock + 19 * 9], '\n');
  EXPECT_EQ(line1.substr(8 * 9, 9), "       10");  // node count
  EXPECT_EQ(text.substr(eblock + 19 * 9 + 1, 2 * 9 + 1).back(), '\n');
  EXPECT_NE(text.find("\n       -1\n"), std::string::npos);

  ASSERT_TRUE(write_mesh(tet_block(), Format::kCdb, dir_ / "t.cdb"));
  const std::string lin = read(dir_ / "t.cdb");
  EXPECT_NE(lin.find("ET,1,185\n"), std::string::npos);
  // First tet (1 2 5 14) as the degenerate SOLID185: I J K K L L L L.
  EXPECT_NE(lin.find("        8        0        1        1        2        5        5       14       14       14       14\n"),
            std::string::npos);
}

TEST_F(ExportTest, CdbOrientationIsAnElementCoordinateSystem) {
  Mesh m = hex_block();
  ASSERT_TRUE(write_mesh(m, Format::kCdb, dir_ / "plain.cdb"));
  EXPECT_EQ(read(dir_ / "plain.cdb").find("LOCAL,"), std::string::npos);
  m.orientation.enabled = true;
  m.orientation.radial = {0, 1, 0};  // R along y, T along -x: 90 degrees about z
  m.orientation.tangential = {-1, 0, 0};
  ASSERT_TRUE(write_mesh(m, Format::kCdb, dir_ / "o.cdb"));
  std::string text = read(dir_ / "o.cdb");
  EXPECT_NE(text.find("LOCAL,11,0,0,0,0,90,0,0\nCSYS,0\n"), std::string::npos);
  // esys (field 5) of every element is 11.
  const auto eblock = text.find("(19i9)\n") + 7;
  EXPECT_EQ(text.substr(eblock + 4 * 9, 9), "       11");
  // R tilted out of the section plane: a rotation about the new y.
  m.orientation.radial = {std::sqrt(0.5), 0, -std::sqrt(0.5)};
  m.orientation.tangential = {0, 1, 0};
  ASSERT_TRUE(write_mesh(m, Format::kCdb, dir_ / "t.cdb"));
  text = read(dir_ / "t.cdb");
  const auto local = text.find("LOCAL,11,0,0,0,0,");
  ASSERT_NE(local, std::string::npos);
  double a = 0, b = 0, c = 0;
  ASSERT_EQ(std::sscanf(text.c_str() + local, "LOCAL,11,0,0,0,0,%lf,%lf,%lf", &a, &b, &c), 3);
  EXPECT_NEAR(a, 0, 1e-12);
  EXPECT_NEAR(b, 0, 1e-12);
  EXPECT_NEAR(c, 45, 1e-12);  // Ry(45) takes x to (cos 45, 0, -sin 45)
}

TEST_F(ExportTest, CdbTiesAreConstraintEquations) {
  const Mesh m = tied_hexes();
  ASSERT_TRUE(write_mesh(m, Format::kCdb, dir_ / "t.cdb"));
  const std::string text = read(dir_ / "t.cdb");
  EXPECT_EQ(count(text, "CE,NEXT,0,"), 3 * m.ties.size());
  const std::string c = std::to_string(m.ties.back().dependent);
  EXPECT_NE(text.find("CE,NEXT,0," + c + ",UZ,1,5,UZ,-0.25,6,UZ,-0.25\nCE,HIGH,0,7,UZ,-0.25,8,UZ,-0.25\n"),
            std::string::npos);
}

TEST_F(ExportTest, MshUsesGmshTet10Order) {
  const Mesh m = tet10_block();
  ASSERT_TRUE(write_mesh(m, Format::kMsh, dir_ / "q.msh"));
  const std::string text = read(dir_ / "q.msh");
  EXPECT_EQ(text.rfind("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n", 0), 0u);
  EXPECT_NE(text.find("$PhysicalNames\n2\n3 1 \"WALL\"\n3 2 \"LUMEN\"\n$EndPhysicalNames"), std::string::npos);
  // Element 1 of the WALL block (entity 1, type 11, 24 elements).
  const auto block = text.find("3 1 11 24\n");
  ASSERT_NE(block, std::string::npos);
  const auto el = m.element(0);
  std::string expected = "1";
  for (std::size_t k : {0, 1, 2, 3, 4, 5, 6, 7, 9, 8}) expected += " " + std::to_string(el[k]);
  EXPECT_EQ(text.substr(block + 10, expected.size() + 1), expected + "\n");
}

TEST_F(ExportTest, VtuHasCellTypesMaterialsFieldsAndProvenance) {
  Mesh m = hex_block();
  m.provenance.add("fixture", "hex_block");
  m.provenance.add("note", "a <b> & \"c\" -- d");
  ExportOptions o;
  o.point_fields.push_back({"displacement", std::vector<Point3>(m.nodes.size(), Point3{0, 0, -0.25})});
  ASSERT_TRUE(write_mesh(m, Format::kVtu, dir_ / "h.vtu", o));
  const std::string text = read(dir_ / "h.vtu");
  // VTK_HEXAHEDRON (12) for every cell, never VTK_VOXEL (11).
  EXPECT_NE(text.find("Name=\"types\" format=\"ascii\">\n12 12 12 12 12 12 12 12\n        </DataArray>"), std::string::npos);
  EXPECT_NE(text.find("Name=\"material\" format=\"ascii\">\n1 1 1 1 2 2 2 2\n"), std::string::npos);
  EXPECT_NE(text.find("Name=\"units\" NumberOfTuples=\"2\" format=\"ascii\">109 109<"), std::string::npos);
  EXPECT_NE(text.find("<!-- fixture: hex_block -->"), std::string::npos);
  EXPECT_NE(text.find("<!-- note: a <b> & \"c\" -~ d -->"), std::string::npos);  // no "--" inside a comment
  EXPECT_NE(text.find("Name=\"note\" NumberOfTuples=\"16\""), std::string::npos);
  EXPECT_EQ(count(text, "0 0 -0.25\n"), m.nodes.size());
  Mesh oriented = m;
  oriented.orientation.enabled = true;
  ASSERT_TRUE(write_mesh(oriented, Format::kVtu, dir_ / "o.vtu"));
  EXPECT_NE(read(dir_ / "o.vtu").find("Name=\"orientation_tangential\" NumberOfTuples=\"1\" "
                                      "NumberOfComponents=\"3\" format=\"ascii\">0 1 0<"),
            std::string::npos);
  ASSERT_TRUE(write_mesh(tet10_block(), Format::kVtu, dir_ / "q.vtu"));
  EXPECT_NE(read(dir_ / "q.vtu").find("24 24 24"), std::string::npos);
}

TEST_F(ExportTest, BadMeshesAreRefusedWithoutAFile) {
  Mesh m = hex_block();
  m.connectivity[3] = 99;
  for (Format f : {Format::kInp, Format::kCdb, Format::kMsh, Format::kVtu}) {
    Status s = write_mesh(m, f, dir_ / "bad.out");
    EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument) << format_name(f);
    EXPECT_NE(s.message().find("node 99"), std::string::npos) << s.message();
  }
  ExportOptions o;
  o.point_fields.push_back({"u", std::vector<Point3>(3)});
  Status s = write_mesh(hex_block(), Format::kVtu, dir_ / "bad.vtu", o);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("'u' has 3 values for 27 nodes"), std::string::npos) << s.message();
  EXPECT_TRUE(listing().empty());
}

TEST_F(ExportTest, UnwritableDirectoryGivesAnErrorNamingTheFile) {
  const fs::path missing = dir_ / "no" / "such" / "dir" / "m.inp";
  for (Format f : {Format::kInp, Format::kCdb, Format::kMsh, Format::kVtu}) {
    Status s = write_mesh(hex_block(), f, missing);
    EXPECT_FALSE(s.is_ok());
    EXPECT_NE(s.message().find(missing.parent_path().string()), std::string::npos) << s.message();
  }
  // A parent that is a file, not a directory (ENOTDIR, which root cannot override).
  ASSERT_TRUE(write_file_atomically(dir_ / "plain", std::string("x")));
  Status s = write_mesh(hex_block(), Format::kMsh, dir_ / "plain" / "m.msh");
  EXPECT_EQ(s.code(), ErrorCode::kIo);
  EXPECT_NE(s.message().find("plain"), std::string::npos) << s.message();
  auto stream = open_inp_stream(dir_ / "plain" / "m.inp", {});
  ASSERT_FALSE(stream.is_ok());
  EXPECT_NE(stream.status().message().find("m.inp"), std::string::npos);
  EXPECT_EQ(listing(), std::vector<std::string>{"plain"});
}

TEST_F(ExportTest, ExistingFileIsReplacedWholeOrNotAtAll) {
  ASSERT_TRUE(write_file_atomically(dir_ / "m.inp", std::string("old\n")));
  Mesh bad = hex_block();
  bad.connectivity[0] = 0;
  EXPECT_FALSE(write_mesh(bad, Format::kInp, dir_ / "m.inp").is_ok());
  EXPECT_EQ(read(dir_ / "m.inp"), "old\n");
  ASSERT_TRUE(write_mesh(hex_block(), Format::kInp, dir_ / "m.inp"));
  EXPECT_EQ(read(dir_ / "m.inp").rfind("*HEADING", 0), 0u);
  EXPECT_EQ(listing(), std::vector<std::string>{"m.inp"});
}

// Streams a 2 x 2 x 3 grid layer by layer; the upper layer is LUMEN.
Status stream_layers(MeshSink& sink, int layers, bool finish = true) {
  auto plane = [](int k) {
    std::vector<Point3> p;
    for (int j = 0; j < 3; ++j) {
      for (int i = 0; i < 3; ++i) p.push_back({0.5 * i, 0.5 * j, 0.5 * k});
    }
    return p;
  };
  WOOD3D_RETURN_IF_ERROR(sink.add_nodes(plane(0)));
  for (int k = 0; k < layers; ++k) {
    WOOD3D_RETURN_IF_ERROR(sink.add_nodes(plane(k + 1)));
    std::vector<NodeId> c;
    for (int j = 0; j < 2; ++j) {
      for (int i = 0; i < 2; ++i) {
        const NodeId n0 = 1 + i + 3 * j + 9 * k;
        for (NodeId v : {n0, n0 + 1, n0 + 4, n0 + 3, n0 + 9, n0 + 10, n0 + 13, n0 + 12}) c.push_back(v);
      }
    }
    WOOD3D_RETURN_IF_ERROR(sink.add_elements(ElementType::kHex8, k % 2 ? Material::kLumen : Material::kWall, c));
  }
  return finish ? sink.finish() : Status::ok();
}

TEST_F(ExportTest, StreamWritesOneNodeBlockThenTheElementsAndRangesAtTheEnd) {
  auto sink = open_inp_stream(dir_ / "s.inp", {});
  ASSERT_TRUE(sink.is_ok()) << sink.status().to_string();
  ASSERT_TRUE(stream_layers(**sink, 3, false));
  EXPECT_FALSE(fs::exists(dir_ / "s.inp"));  // not before finish()
  ASSERT_TRUE((*sink)->finish());
  EXPECT_EQ(listing(), std::vector<std::string>{"s.inp"});
  const std::string text = read(dir_ / "s.inp");
  // One *NODE block (meshio reads no other), the elements joined after it.
  EXPECT_EQ(count(text, "*NODE\n"), 1u);
  EXPECT_EQ(count(text, "*ELEMENT, TYPE=C3D8\n"), 1u);
  EXPECT_LT(text.find("*NODE\n"), text.find("*ELEMENT"));
  EXPECT_EQ(inp_block(text, "*ELSET, ELSET=WALL, GENERATE"), (std::vector<std::string>{"1, 4, 1", "9, 12, 1"}));
  EXPECT_EQ(count(text, "*ELSET, ELSET=WALL, GENERATE\n"), 2u) << "one keyword per run (meshio reads one line each)";
  EXPECT_EQ(inp_block(text, "*ELSET, ELSET=LUMEN, GENERATE"), std::vector<std::string>{"5, 8, 1"});
  EXPECT_EQ(inp_block(text, "*NSET, NSET=NALL, GENERATE"), std::vector<std::string>{"1, 36, 1"});
  // The same mesh through MeshBuilder and write_mesh gives the same elements.
  Mesh m;
  MeshBuilder b(m);
  ASSERT_TRUE(stream_layers(b, 3));
  ASSERT_TRUE(write_mesh(m, Format::kInp, dir_ / "w.inp"));
  const std::string whole = read(dir_ / "w.inp");
  EXPECT_EQ(inp_block(text, "*ELEMENT"), inp_block(whole, "*ELEMENT"));
  EXPECT_EQ(inp_block(text, "*NODE"), inp_block(whole, "*NODE"));
  EXPECT_FALSE((*sink)->add_nodes(std::vector<Point3>(1)).is_ok());  // finished
}

TEST_F(ExportTest, AbandonedOrFailedStreamLeavesNoFile) {
  {
    auto sink = open_inp_stream(dir_ / "a.inp", {});
    ASSERT_TRUE(sink.is_ok());
    ASSERT_TRUE(stream_layers(**sink, 2, false));
    EXPECT_EQ(listing().size(), 2u);  // the temporaries (the file and its elements), under other names
    EXPECT_FALSE(fs::exists(dir_ / "a.inp"));
  }
  EXPECT_TRUE(listing().empty());
  auto sink = open_inp_stream(dir_ / "f.inp", {});
  ASSERT_TRUE(sink.is_ok());
  ASSERT_TRUE((*sink)->add_nodes(std::vector<Point3>(8)));
  const std::vector<NodeId> ahead = {1, 2, 3, 4, 5, 6, 7, 9};  // node 9 has not arrived
  Status s = (*sink)->add_elements(ElementType::kHex8, Material::kWall, ahead);
  EXPECT_EQ(s.code(), ErrorCode::kInternal);
  EXPECT_NE(s.message().find("f.inp"), std::string::npos);
  EXPECT_NE(s.message().find("node 9"), std::string::npos);
  EXPECT_FALSE((*sink)->finish().is_ok());  // the first error sticks
  sink->reset();
  EXPECT_TRUE(listing().empty());
}

// A write that fails half way (here: the file size limit, EFBIG; a full
// disk takes the same path) stops the stream with an error naming the file
// and leaves nothing behind, not even the temporary.
TEST_F(ExportTest, WriteErrorMidStreamLeavesNoFile) {
  struct rlimit saved {};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  auto* previous = std::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of the signal
  struct rlimit small = saved;
  small.rlim_cur = 1 << 20;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  auto sink = open_inp_stream(dir_ / "big.inp", {});
  ASSERT_TRUE(sink.is_ok());
  Status s;
  std::vector<Point3> nodes(100000, Point3{1.25, 2.5, 3.75});
  for (int i = 0; i < 200 && s.is_ok(); ++i) s = (*sink)->add_nodes(nodes);  // ~2 MB per call
  if (s.is_ok()) s = (*sink)->finish();
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, previous);
  EXPECT_EQ(s.code(), ErrorCode::kIo);
  EXPECT_NE(s.message().find("big.inp"), std::string::npos) << s.message();
  EXPECT_TRUE(listing().empty());  // the temporary went with the error
  EXPECT_FALSE((*sink)->finish().is_ok());
  sink->reset();
  EXPECT_TRUE(listing().empty());
}

TEST_F(ExportTest, StreamTieNamingAFutureNodeIsRefused) {
  auto sink = open_inp_stream(dir_ / "t.inp", {});
  ASSERT_TRUE(sink.is_ok());
  ASSERT_TRUE((*sink)->add_nodes(std::vector<Point3>(2)));
  const std::vector<NodeTie> ties = {{1, {{2, 0.5}, {3, 0.5}}}};
  EXPECT_FALSE((*sink)->add_ties(ties).is_ok());
}

}  // namespace
}  // namespace wood3d::mesh

namespace wood3d::mesh {
namespace {

// The analysis takes the octree's ties back from the .inp to share each tied
// node's force out to the corners it hangs on: every equation, every term.
TEST_F(ExportTest, InpEquationsReadBackWithTheirWeights) {
  const Mesh m = tied_hexes();
  ASSERT_FALSE(m.ties.empty());
  ASSERT_TRUE(write_mesh(m, Format::kInp, dir_ / "tied.inp"));
  auto back = read_inp(dir_ / "tied.inp");
  ASSERT_TRUE(back.is_ok()) << back.status().to_string();
  ASSERT_EQ(back->equations.size(), 3 * m.ties.size());
  for (std::size_t e = 0; e < back->equations.size(); ++e) {
    const NodeTie& tie = m.ties[e / 3];
    const auto& terms = back->equations[e].terms;
    ASSERT_EQ(terms.size(), tie.independents.size() + 1);
    const int dof = static_cast<int>(e % 3) + 1;
    EXPECT_EQ(back->file_node_ids[static_cast<std::size_t>(terms[0].node - 1)], tie.dependent);
    for (std::size_t t = 0; t < terms.size(); ++t) EXPECT_EQ(terms[t].dof, dof);
    for (std::size_t t = 1; t < terms.size(); ++t) {
      EXPECT_EQ(back->file_node_ids[static_cast<std::size_t>(terms[t].node - 1)], tie.independents[t - 1].first);
      EXPECT_NEAR(-terms[t].coefficient / terms[0].coefficient, tie.independents[t - 1].second, 1e-12);
    }
  }
}

}  // namespace
}  // namespace wood3d::mesh

namespace wood3d::mesh {
namespace {

void write_text(const std::filesystem::path& p, const std::string& text) { ASSERT_TRUE(write_file_atomically(p, text).is_ok()); }

const char* kOneHex =
    "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 1, 1, 0\n4, 0, 1, 0\n5, 0, 0, 1\n6, 1, 0, 1\n7, 1, 1, 1\n8, 0, 1, 1\n"
    "*ELEMENT, TYPE=C3D8, ELSET=WALL\n1, 1, 2, 3, 4, 5, 6, 7, 8\n";

// Sizes stated in a deck are checked before anything is allocated for them,
// and the error names the line.
TEST_F(ExportTest, InpHugeEquationTermCountIsRefusedNamingTheLine) {
  write_text(dir_ / "eq.inp", std::string(kOneHex) + "*EQUATION\n1431655766\n1, 1, 1.0, 2, 1, -1.0\n");
  const auto r = read_inp(dir_ / "eq.inp");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::kCorrupt);
  EXPECT_NE(r.status().message().find("eq.inp:13: *EQUATION: 1431655766 terms, expected 1 to 1000"), std::string::npos)
      << r.status().message();
}

TEST_F(ExportTest, InpHugeGenerateRangeIsRefusedWithoutExpandingIt) {
  write_text(dir_ / "gen.inp", std::string(kOneHex) + "*ELSET, ELSET=LUMEN, GENERATE\n1, 1000000000\n");
  const auto r = read_inp(dir_ / "gen.inp");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("GENERATE 1, 1000000000 names 1000000000 elements, the mesh has 1"), std::string::npos)
      << r.status().message();
  write_text(dir_ / "gen2.inp", std::string(kOneHex) + "*ELSET, ELSET=LUMEN, GENERATE\n1, 9223372036854775807, 4611686018427387904\n");
  const auto wrap = read_inp(dir_ / "gen2.inp");
  EXPECT_FALSE(wrap.is_ok());
  // A valid range still marks the lumen.
  write_text(dir_ / "gen3.inp", std::string(kOneHex) + "*ELSET, ELSET=LUMEN, GENERATE\n1, 1, 1\n");
  const auto ok = read_inp(dir_ / "gen3.inp");
  ASSERT_TRUE(ok.is_ok()) << ok.status().to_string();
  EXPECT_EQ(ok->mesh.materials[0], Material::kLumen);
}

TEST_F(ExportTest, InpFromADeviceIsRefused) {
  const auto r = read_inp("/dev/zero");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("/dev/zero: a character device"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace wood3d::mesh
