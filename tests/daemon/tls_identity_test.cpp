// SPDX-License-Identifier: AGPL-3.0-or-later
// The control server's TLS: plain HTTP refused beyond loopback, the
// self-signed pair made once (0600) and kept, made anew for another
// address, and a configured pair checked (tests/daemon/control_tls.sh
// serves HTTPS with them and talks to the daemon).
#include "tls_identity.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "control_server.h"
#include "wood3d/base/file_util.h"

namespace wood3d::daemon {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("wood3d-tls-" + std::to_string(::getpid()) + "-" +
                                               ::testing::UnitTest::GetInstance()->current_test_info()->name());
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

TEST(ControlServerTls, PlainHttpIsRefusedBeyondLoopback) {
  ControlState state;
  ControlServer server(state, fs::temp_directory_path(), "0123456789abcdef0123");
  const Status st = server.start("0.0.0.0", 0);
  EXPECT_EQ(st.code(), ErrorCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("over plain HTTP"), std::string::npos) << st.message();
}

TEST(ControlServerTls, TheSelfMadePairIsMadeOnceAndKept) {
  TempDir dir;
  Result<TlsIdentity> first = prepare_tls_identity({}, dir.path, "192.0.2.7");
  ASSERT_TRUE(first.is_ok()) << first.status().message();
  EXPECT_TRUE(first->made);
  EXPECT_EQ(first->fingerprint.size(), 32u * 3 - 1);  // "AB:CD:..." for 32 bytes
  for (const fs::path& f : {first->files.certificate, first->files.key})
    EXPECT_EQ(fs::status(f).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write) << f;
  Result<TlsIdentity> again = prepare_tls_identity({}, dir.path, "192.0.2.7");
  ASSERT_TRUE(again.is_ok());
  EXPECT_FALSE(again->made);
  EXPECT_EQ(again->fingerprint, first->fingerprint);
  // Loopback is named too; another address is not: a new pair.
  EXPECT_FALSE(prepare_tls_identity({}, dir.path, "127.0.0.1")->made);
  Result<TlsIdentity> other = prepare_tls_identity({}, dir.path, "192.0.2.8");
  ASSERT_TRUE(other.is_ok());
  EXPECT_TRUE(other->made);
  EXPECT_NE(other->fingerprint, first->fingerprint);
}

TEST(ControlServerTls, AConfiguredPairIsChecked) {
  TempDir dir;
  Result<TlsIdentity> a = prepare_tls_identity({}, dir.path / "a", "192.0.2.7");
  Result<TlsIdentity> b = prepare_tls_identity({}, dir.path / "b", "192.0.2.7");
  ASSERT_TRUE(a.is_ok() && b.is_ok());
  Result<TlsIdentity> ok = prepare_tls_identity(a->files, dir.path, "192.0.2.7");
  ASSERT_TRUE(ok.is_ok());
  EXPECT_EQ(ok->fingerprint, a->fingerprint);
  EXPECT_FALSE(fs::exists(dir.path / "tls"));  // nothing made beside a configured pair
  Result<TlsIdentity> mixed = prepare_tls_identity({a->files.certificate, b->files.key}, dir.path, "192.0.2.7");
  EXPECT_EQ(mixed.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(mixed.status().message().find("not the key of tls_certificate " + a->files.certificate.string()), std::string::npos)
      << mixed.status().message();
  ASSERT_TRUE(write_file_atomically(dir.path / "junk.pem", std::string("junk\n")).is_ok());
  Result<TlsIdentity> junk = prepare_tls_identity({dir.path / "junk.pem", a->files.key}, dir.path, "192.0.2.7");
  EXPECT_NE(junk.status().message().find("tls_certificate " + (dir.path / "junk.pem").string() + ": not a PEM certificate"),
            std::string::npos)
      << junk.status().message();
}

}  // namespace
}  // namespace wood3d::daemon
