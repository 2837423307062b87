// SPDX-License-Identifier: AGPL-3.0-or-later
#include "wood3d/base/file_util.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <array>
#include <filesystem>
#include <vector>

#include "wood3d/base/staged_directory.h"
#include "../support/temp_dir.h"

namespace wood3d {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) { return test_support::fresh_dir("test", name); }

std::size_t entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

TEST(FileUtil, AtomicWriteReplacesAndLeavesNoTemporary) {
  const fs::path dir = fresh_dir("atomic");
  ASSERT_TRUE(write_file_atomically(dir / "a.json", std::string("{\"v\": 1}\n")).is_ok());
  ASSERT_TRUE(write_file_atomically(dir / "a.json", std::string("{\"v\": 2}\n")).is_ok());
  EXPECT_EQ(*read_file(dir / "a.json"), "{\"v\": 2}\n");
  EXPECT_EQ(entries(dir), 1u);
  fs::remove_all(dir);
}

TEST(FileUtil, ASecretIsNeverReadableByOthers) {
  const fs::path dir = fresh_dir("secret");
  const mode_t old = ::umask(0);  // the mode is the file's own, not the umask's luck
  ASSERT_TRUE(write_file_atomically(dir / "token", std::string("0123456789abcdef\n"), 0600).is_ok());
  ASSERT_TRUE(write_file_atomically(dir / "plain", std::string("x\n")).is_ok());
  ::umask(old);
  struct stat st {};
  ASSERT_EQ(::stat((dir / "token").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat((dir / "plain").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
  EXPECT_EQ(*read_file(dir / "token"), "0123456789abcdef\n");
  fs::remove_all(dir);
}

TEST(FileUtil, PartsAreWrittenInOrderAsOneFile) {
  const fs::path dir = fresh_dir("parts");
  const std::string head = "head\n";
  const std::vector<std::uint8_t> body = {0, 1, 2, 255};
  const std::array<std::span<const std::uint8_t>, 3> parts = {
      std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(head.data()), head.size()),
      std::span<const std::uint8_t>(), std::span<const std::uint8_t>(body)};
  ASSERT_TRUE(write_parts_atomically(dir / "f", parts).is_ok());
  EXPECT_EQ(*read_file(dir / "f"), std::string("head\n\0\1\2\xff", 9));
  EXPECT_EQ(entries(dir), 1u);
  fs::remove_all(dir);
}

TEST(FileUtil, WriteIntoAMissingDirectoryNamesThePath) {
  const Status s = write_file_atomically("/nonexistent-wood3d/x.png", std::string("x"));
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find("/nonexistent-wood3d"), std::string::npos) << s.message();
}

TEST(StagedDirectory, NothingAppearsUntilCommitAndAbandonLeavesNothing) {
  const fs::path dir = fresh_dir("staged");
  {
    Result<StagedDirectory> staged = StagedDirectory::create(dir / "out", false);
    ASSERT_TRUE(staged.is_ok()) << staged.status().to_string();
    ASSERT_TRUE(write_file_atomically(staged->path() / "f", std::string("x")).is_ok());
    EXPECT_FALSE(fs::exists(dir / "out"));
  }  // dropped without commit
  EXPECT_EQ(entries(dir), 0u);

  Result<StagedDirectory> staged = StagedDirectory::create(dir / "out", false);
  ASSERT_TRUE(staged.is_ok());
  ASSERT_TRUE(write_file_atomically(staged->path() / "f", std::string("x")).is_ok());
  ASSERT_TRUE(staged->commit().is_ok());
  EXPECT_TRUE(fs::exists(dir / "out" / "f"));
  EXPECT_EQ(entries(dir), 1u);
  fs::remove_all(dir);
}

TEST(StagedDirectory, AnExistingOutputNeedsForceAndIsThenReplacedWhole) {
  const fs::path dir = fresh_dir("force");
  fs::create_directories(dir / "out");
  ASSERT_TRUE(write_file_atomically(dir / "out" / "old", std::string("x")).is_ok());
  Result<StagedDirectory> refused = StagedDirectory::create(dir / "out", false);
  ASSERT_FALSE(refused.is_ok());
  EXPECT_NE(refused.status().message().find("--force"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "out" / "old"));

  Result<StagedDirectory> staged = StagedDirectory::create(dir / "out", true);
  ASSERT_TRUE(staged.is_ok());
  ASSERT_TRUE(write_file_atomically(staged->path() / "new", std::string("y")).is_ok());
  ASSERT_TRUE(staged->commit().is_ok());
  EXPECT_FALSE(fs::exists(dir / "out" / "old"));
  EXPECT_TRUE(fs::exists(dir / "out" / "new"));
  EXPECT_EQ(entries(dir), 1u);
  fs::remove_all(dir);
}

TEST(FileUtil, OpenBeneathServesOnlyRegularFilesInside) {
  const fs::path dir = fresh_dir("beneath");
  fs::create_directories(dir / "root" / "sub");
  ASSERT_TRUE(write_file_atomically(dir / "root" / "sub" / "a.txt", std::string("inside\n")).is_ok());
  ASSERT_TRUE(write_file_atomically(dir / "secret", std::string("outside\n")).is_ok());
  fs::create_symlink(dir / "secret", dir / "root" / "link");
  fs::create_directory_symlink(dir, dir / "root" / "up");
  fs::create_symlink("/dev/zero", dir / "root" / "zero");
  ASSERT_EQ(::mkfifo((dir / "root" / "fifo").c_str(), 0600), 0);

  Result<OpenedFile> ok = open_regular_beneath(dir / "root", "sub/a.txt");
  ASSERT_TRUE(ok.is_ok()) << ok.status().to_string();
  EXPECT_EQ(ok->size, 7u);
  for (const char* rel : {"link", "up/secret", "zero", "fifo", "sub", "../secret", "/etc/passwd", "sub/../sub/a.txt", ""}) {
    const Result<OpenedFile> r = open_regular_beneath(dir / "root", rel);
    EXPECT_FALSE(r.is_ok()) << rel;
    EXPECT_EQ(r.status().code(), ErrorCode::kInvalidArgument) << rel << ": " << r.status().to_string();
  }
  EXPECT_EQ(open_regular_beneath(dir / "root", "sub/none").status().code(), ErrorCode::kNotFound);
  // The FIFO is refused at once (nobody writes to it), naming what it is.
  const Result<OpenedFile> fifo = open_regular_beneath(dir / "root", "fifo");
  EXPECT_NE(fifo.status().message().find("a FIFO (mode 0600)"), std::string::npos) << fifo.status().message();
}

TEST(FileUtil, ReadFileRefusesDevicesAndOversizedFiles) {
  const fs::path dir = fresh_dir("readfile");
  const Result<std::string> zero = read_file("/dev/zero");
  EXPECT_EQ(zero.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(zero.status().message().find("/dev/zero: a character device"), std::string::npos) << zero.status().message();
  EXPECT_EQ(read_file(dir).status().code(), ErrorCode::kInvalidArgument);
  ASSERT_TRUE(write_file_atomically(dir / "f", std::string(100, 'x')).is_ok());
  EXPECT_TRUE(read_file(dir / "f", 100).is_ok());
  const Result<std::string> big = read_file(dir / "f", 99);
  EXPECT_EQ(big.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(big.status().message().find("100 bytes, more than the 99 allowed"), std::string::npos) << big.status().message();
}

}  // namespace
}  // namespace wood3d
