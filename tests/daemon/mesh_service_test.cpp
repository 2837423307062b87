// SPDX-License-Identifier: AGPL-3.0-or-later
// The console's ROI mesh through the control API (POST/GET
// /v1/sessions/<id>/mesh, mesh_service.h): bad requests get an error in
// words and write nothing; a good one meshes the box of the session's masks
// in every export format, served by the files route.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <thread>

#include "control_api.h"
#include "wood3d/pipeline/image_io.h"

namespace wood3d::daemon {
namespace {

namespace fs = std::filesystem;
using ordered_json = nlohmann::ordered_json;

constexpr const char* kToken = "0123456789abcdef0123456789abcdef";

class MeshServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = fs::temp_directory_path() / ("wood3d-mesh-api-" + std::to_string(::getpid()));
    fs::remove_all(data_);
    // Sections 0, 1 and 3 segmented (2 cut, not imaged): 64 x 48 px masks
    // of square cells, walls 4 px thick every 16 px.
    const fs::path masks = data_ / "sessions" / "S1" / "pipeline" / "masks";
    fs::create_directories(masks);
    fs::create_directories(data_ / "sessions" / "S2");
    ImageU8 m;
    m.reset(64, 48, 1, 0);
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 64; ++x) m.row(y)[x] = (x % 16 < 4 || y % 16 < 4) ? 255 : 0;
    for (const char* name : {"0000.png", "0001.png", "0003.png"}) ASSERT_TRUE(pipeline::write_png(masks / name, m).is_ok());
    api_.emplace(state_, data_, kToken);  // one API (and its mesh service) for the whole test
  }
  void TearDown() override {
    api_.reset();  // waits for a running job
    fs::remove_all(data_);
  }

  ApiReply call(const std::string& method, const std::string& path, const std::string& body = "") {
    return api_->handle({method, path, {{"Host", "x"}, {"authorization", std::string("Bearer ") + kToken}}, body});
  }
  std::string error_of(const ApiReply& r) { return ordered_json::parse(r.body).value("error", std::string()); }

  fs::path data_;
  ControlState state_;
  std::optional<ControlApi> api_;
};

TEST_F(MeshServiceTest, BadRequestsAreRefusedInWordsAndWriteNothing) {
  const std::string url = "/v1/sessions/S1/mesh";
  const struct {
    std::string body;
    int status;
    std::string words;
  } cases[] = {
      {R"({"roi": [40, 0, 32, 16]})", 400, "roi 40,0,32,16: outside the volume (64 x 48 pixels)"},
      {R"({"roi": [0, 0, 16, 16], "type": "quad"})", 400, "type 'quad': expected hex, tet or octree"},
      {R"({"roi": [0, 0, 16, 16], "bin": 0})", 400, "bin 0: expected an integer from 1 to 64"},
      {R"({"roi": [-1, 0, 16, 16]})", 400, "roi[x] -1: expected an integer from 0"},
      {R"({"roi": [0, 0, 0, 16]})", 400, "roi[w] 0: expected an integer from 1"},
      {R"({"roi": [0, 0, 16]})", 400, "roi: expected [x, y, w, h]"},
      {R"({"roi": [0, 0, 16, 16], "sections": [0, 7]})", 400, "sections[1] 7: expected an integer from 0 to 3"},
      {R"({"roi": [0, 0, 16, 16], "sections": [3, 1]})", 400, "last before first"},
      {R"({"roi": [0, 0, 16, 16], "colour": "red"})", 400, "unknown field 'colour'"},
      {"not json", 400, "expected a JSON object"},
  };
  for (const auto& c : cases) {
    const ApiReply r = call("POST", url, c.body);
    EXPECT_EQ(r.status, c.status) << c.body << ": " << r.body;
    EXPECT_NE(error_of(r).find(c.words), std::string::npos) << c.body << ": " << r.body;
  }
  EXPECT_EQ(call("POST", "/v1/sessions/S9/mesh", R"({"roi": [0, 0, 16, 16]})").status, 404);
  const ApiReply none = call("POST", "/v1/sessions/S2/mesh", R"({"roi": [0, 0, 16, 16]})");
  EXPECT_EQ(none.status, 409);
  EXPECT_NE(error_of(none).find("no section has been segmented yet"), std::string::npos) << none.body;
  EXPECT_EQ(call("DELETE", url).status, 405);
  EXPECT_FALSE(fs::exists(data_ / "sessions" / "S1" / "pipeline" / "meshes"));
  EXPECT_EQ(ordered_json::parse(call("GET", url).body)["state"], "none");
}

TEST_F(MeshServiceTest, ABoxIsMeshedInEveryFormatAndServed) {
  const ApiReply started = call("POST", "/v1/sessions/S1/mesh", R"({"roi": [0, 0, 36, 36], "type": "hex", "bin": 2})");
  ASSERT_EQ(started.status, 202) << started.body;
  ordered_json job;
  for (int i = 0; i < 600; ++i) {
    job = ordered_json::parse(call("GET", "/v1/sessions/S1/mesh").body);
    if (job["state"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(job["state"], "done") << job.dump();
  EXPECT_EQ(job["job"], "001");
  EXPECT_EQ(job["request"]["sections"], ordered_json({0, 3}));
  // 18 x 18 x (4 sections x 16 layers: 15 µm over 0.94 µm), of which the walls.
  EXPECT_GT(job["report"]["elements"].get<int>(), 500) << job["report"].dump();
  EXPECT_EQ(job["report"]["grid"], ordered_json({18, 18, 64}));
  for (const char* format : {"msh", "vtu", "inp", "cdb"}) {
    const std::string rel = job["files"][format];
    EXPECT_EQ(rel, std::string("pipeline/meshes/001/mesh.") + format);
    const ApiReply f = call("GET", "/v1/sessions/S1/files/" + rel);
    EXPECT_EQ(f.status, 200) << rel;
    EXPECT_GT(f.file_size, 1000u) << rel;
  }
  EXPECT_TRUE(fs::exists(data_ / "sessions" / "S1" / "pipeline" / "meshes" / "001" / "volume.nrrd"));
}

// One job at a time: the whole masks at bin 2 (32 x 24 x 64 voxels, four
// formats: about half a second) are still being meshed when the second request comes.
TEST_F(MeshServiceTest, ASecondJobWhileOneRunsIsRefusedInWords) {
  ASSERT_EQ(call("POST", "/v1/sessions/S1/mesh", R"({"roi": [0, 0, 64, 48], "bin": 2})").status, 202);
  const ApiReply second = call("POST", "/v1/sessions/S1/mesh", R"({"roi": [0, 0, 16, 16]})");
  EXPECT_EQ(second.status, 409) << second.body;
  EXPECT_NE(error_of(second).find("a mesh is being made (session S1, job 001): one at a time"), std::string::npos) << second.body;
  EXPECT_EQ(ordered_json::parse(call("GET", "/v1/sessions/S1/mesh").body)["state"], "running");
  EXPECT_FALSE(fs::exists(data_ / "sessions" / "S1" / "pipeline" / "meshes" / "002"));
}

}  // namespace
}  // namespace wood3d::daemon
