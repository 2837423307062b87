// SPDX-License-Identifier: AGPL-3.0-or-later
// Section storage: every kind of crash the session directory can be left in, repaired by
// resume() and accounted for.

#include "wood3d/acquisition/session_store.h"

#include <gtest/gtest.h>

#include <fstream>

#include "wood3d/base/file_util.h"
#include "../support/test_images.h"

namespace wood3d::acquisition {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("wood3d-store-" + std::to_string(::getpid()) + "-" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

using test_support::noisy_image;

class Store : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = scratch(::testing::UnitTest::GetInstance()->current_test_info()->name()); }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<SessionStore> create() {
    Result<std::unique_ptr<SessionStore>> s = SessionStore::create(disk_, dir_, "20261213-0001", {{"species", "spruce"}});
    EXPECT_TRUE(s.is_ok()) << s.status().to_string();
    return std::move(*s);
  }
  std::unique_ptr<SessionStore> resume() {
    Result<std::unique_ptr<SessionStore>> s = SessionStore::resume(disk_, dir_ / "sessions" / "20261213-0001");
    EXPECT_TRUE(s.is_ok()) << s.status().to_string();
    return s.is_ok() ? std::move(*s) : nullptr;
  }
  void store(SessionStore& s, int n) {
    for (int k = 0; k < n; ++k) {
      const int index = s.next_index();
      ASSERT_TRUE(s.record_cut(index).is_ok());
      ASSERT_TRUE(s.put_section(index, noisy_image(64, 48, 3, static_cast<unsigned>(index)), {{"index", index}}).is_ok());
    }
  }
  fs::path manifest() const { return dir_ / "sessions" / "20261213-0001" / "manifest.jsonl"; }
  fs::path section_file(int index, const char* ext) const {
    return dir_ / "sessions" / "20261213-0001" / "sections" / (SessionStore::section_stem(index) + ext);
  }

  fs::path dir_;
  DiskStorage disk_;
};

TEST_F(Store, AConsistentSessionResumesCleanAndContinuesTheNumbering) {
  {
    auto s = create();
    store(*s, 3);
    ASSERT_TRUE(s->record_cut(3).is_ok());
    ASSERT_TRUE(s->put_missing(3, "cut, not imaged: camera timed out").is_ok());
    store(*s, 1);
  }
  auto r = resume();
  ASSERT_NE(r, nullptr);
  EXPECT_TRUE(r->recovery().clean());
  EXPECT_EQ(r->sections().size(), 4u);
  ASSERT_EQ(r->missing().size(), 1u);
  EXPECT_EQ(r->missing()[0].index, 3);
  EXPECT_EQ(r->next_index(), 5);
  EXPECT_EQ(r->info()["species"], "spruce");
  Result<std::optional<fs::path>> open = SessionStore::find_open(dir_);
  ASSERT_TRUE(open.is_ok());
  ASSERT_TRUE(open->has_value());
  ASSERT_TRUE(r->finish({{"sections", 4}}).is_ok());
  open = SessionStore::find_open(dir_);
  EXPECT_FALSE(open->has_value()) << "a finished session is not open";
}

TEST_F(Store, ACutWithoutFilesBecomesACutNotImagedSection) {
  {
    auto s = create();
    store(*s, 2);
    ASSERT_TRUE(s->record_cut(2).is_ok());  // killed during the cycle
  }
  auto r = resume();
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->recovery().cut_not_imaged, std::vector<int>{2});
  EXPECT_EQ(r->next_index(), 3);
  ASSERT_EQ(r->missing().size(), 1u);
  EXPECT_NE(r->missing()[0].reason.find("cut, not imaged"), std::string::npos);
  // And it stays accounted for: a second resume finds nothing to repair.
  r.reset();
  auto again = resume();
  EXPECT_TRUE(again->recovery().clean());
  EXPECT_EQ(again->missing().size(), 1u);
}

TEST_F(Store, BothFilesWithoutTheManifestLineAreRecovered) {
  {
    auto s = create();
    store(*s, 2);
  }
  // Simulate death between the sidecar's rename and the manifest append:
  // take the last section line away again.
  Result<std::string> text = read_file(manifest());
  ASSERT_TRUE(text.is_ok());
  std::string t = *text;
  t.erase(t.rfind("{\"kind\":\"section\""));
  ASSERT_TRUE(write_file_atomically(manifest(), t).is_ok());
  auto r = resume();
  EXPECT_EQ(r->recovery().recovered, std::vector<int>{1});
  EXPECT_EQ(r->sections().size(), 2u);
  EXPECT_TRUE(r->missing().empty());
}

TEST_F(Store, APngWithoutItsSidecarIsRemovedAndTheSectionAccounted) {
  {
    auto s = create();
    store(*s, 1);
    ASSERT_TRUE(s->record_cut(1).is_ok());
  }
  std::ofstream(section_file(1, ".png")) << "half a png";
  std::ofstream(section_file(1, ".png").parent_path() / ".0001.json.tmp-99-0") << "{";
  auto r = resume();
  EXPECT_EQ(r->recovery().cut_not_imaged, std::vector<int>{1});
  EXPECT_EQ(r->recovery().temporaries_removed, 1);
  EXPECT_FALSE(fs::exists(section_file(1, ".png")));
}

TEST_F(Store, ATornLastLineIsDroppedAndACorruptedFileIsNamed) {
  {
    auto s = create();
    store(*s, 3);
  }
  {
    std::ofstream m(manifest(), std::ios::app);
    m << "{\"kind\":\"cut\",\"ind";  // the crash came mid-append
  }
  {
    std::fstream png(section_file(1, ".png"), std::ios::in | std::ios::out | std::ios::binary);
    png.seekp(40);
    png.put('\x55');
  }
  auto r = resume();
  ASSERT_NE(r, nullptr);
  EXPECT_TRUE(r->recovery().torn_line_dropped);
  ASSERT_EQ(r->recovery().problems.size(), 1u);
  EXPECT_NE(r->recovery().problems[0].find("0001.png"), std::string::npos) << r->recovery().problems[0];
  EXPECT_NE(r->recovery().problems[0].find("checksum"), std::string::npos);
  EXPECT_EQ(r->sections().size(), 2u);
  EXPECT_EQ(r->next_index(), 3);
  Result<std::string> text = read_file(manifest());
  EXPECT_EQ(text->back(), '\n') << "the torn tail is gone";
}

// A section damaged after it was stored (a flipped byte, a deleted sidecar)
// is listed missing with the damage as its reason, once: the finish line and
// the manifest add up (stored + missing = cuts).
TEST_F(Store, DamagedSectionsAreListedMissingOnceAndTheCountsAddUp) {
  {
    auto s = create();
    store(*s, 4);
  }
  {
    std::fstream png(section_file(1, ".png"), std::ios::in | std::ios::out | std::ios::binary);
    png.seekp(40);
    png.put('\x55');
  }
  fs::remove(section_file(2, ".json"));
  {
    auto r = resume();
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->recovery().damaged, (std::vector<int>{1, 2}));
    ASSERT_EQ(r->missing().size(), 2u);
    EXPECT_EQ(r->missing()[0].index, 1);
    EXPECT_NE(r->missing()[0].reason.find("damaged after it was stored: "), std::string::npos) << r->missing()[0].reason;
    EXPECT_NE(r->missing()[1].reason.find("0002.json"), std::string::npos) << r->missing()[1].reason;
    EXPECT_EQ(r->sections().size() + r->missing().size(), 4u);
  }
  auto again = resume();  // the second resume finds them listed: nothing new
  ASSERT_NE(again, nullptr);
  EXPECT_TRUE(again->recovery().damaged.empty());
  EXPECT_EQ(again->missing().size(), 2u);
  ASSERT_TRUE(again->finish({}).is_ok());
  const Result<SessionSummary> sum = SessionStore::summarize(dir_ / "sessions" / "20261213-0001");
  ASSERT_TRUE(sum.is_ok());
  EXPECT_EQ(sum->sections, 2);
  EXPECT_EQ(sum->missing, 2);
}

// Finished while the last cut's section could not be stored: the cut is listed.
TEST_F(Store, FinishListsACutWhoseSectionNeverArrived) {
  auto s = create();
  store(*s, 2);
  ASSERT_TRUE(s->record_cut(2).is_ok());
  ASSERT_TRUE(s->finish({}).is_ok());
  ASSERT_EQ(s->missing().size(), 1u);
  EXPECT_EQ(s->missing()[0].index, 2);
  EXPECT_NE(s->missing()[0].reason.find("finished before the section was stored"), std::string::npos);
}

TEST_F(Store, AFullDiskLeavesNothingUnderAFinalNameAndTheWriteCanBeRepeated) {
  FaultyStorage faulty(disk_);
  Result<std::unique_ptr<SessionStore>> created = SessionStore::create(faulty, dir_, "20261213-0001", {});
  ASSERT_TRUE(created.is_ok());
  SessionStore& s = **created;
  ASSERT_TRUE(s.record_cut(0).is_ok());
  faulty.set_full(true);
  const Status st = s.put_section(0, noisy_image(64, 48, 3, 1), {});
  EXPECT_EQ(st.code(), ErrorCode::kNoSpace);
  EXPECT_NE(st.message().find("0000.png"), std::string::npos) << st.message();
  EXPECT_FALSE(fs::exists(section_file(0, ".png")));
  EXPECT_FALSE(fs::exists(section_file(0, ".json")));
  faulty.set_full(false);
  faulty.fail_writes(1, 1);  // the PNG goes through, the sidecar fails: the PNG must go away again
  EXPECT_EQ(s.put_section(0, noisy_image(64, 48, 3, 1), {}).code(), ErrorCode::kIo);
  EXPECT_FALSE(fs::exists(section_file(0, ".png")));
  EXPECT_FALSE(fs::exists(section_file(0, ".json")));
  faulty.fail_writes(1, 2);  // now the manifest line fails: the two complete files stay, unlisted
  EXPECT_EQ(s.put_section(0, noisy_image(64, 48, 3, 1), {}).code(), ErrorCode::kIo);
  EXPECT_TRUE(s.sections().empty());
  ASSERT_TRUE(s.put_section(0, noisy_image(64, 48, 3, 1), {}).is_ok());
  created->reset();
  auto r = resume();
  EXPECT_TRUE(r->recovery().clean());
  EXPECT_EQ(r->sections().size(), 1u);
}

TEST_F(Store, RefusesACutOutOfOrderAndAnExistingSession) {
  auto s = create();
  EXPECT_EQ(s->record_cut(5).code(), ErrorCode::kFailedPrecondition);
  Result<std::unique_ptr<SessionStore>> again = SessionStore::create(disk_, dir_, "20261213-0001", {});
  EXPECT_EQ(again.status().code(), ErrorCode::kFailedPrecondition);
  EXPECT_EQ(SessionStore::create(disk_, dir_, "../x", {}).status().code(), ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace wood3d::acquisition
