// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The certificate and key the control server speaks TLS with (beyond
// loopback, or whenever the config names them). OpenSSL is used in
// tls_identity.cpp alone; this header holds none of its types.
#include <filesystem>
#include <string>

#include "wood3d/base/status.h"

namespace wood3d::daemon {

// [control] tls_certificate and tls_key (PEM files): both or neither.
struct TlsFiles {
  std::filesystem::path certificate;
  std::filesystem::path key;
  bool empty() const { return certificate.empty(); }
};

struct TlsIdentity {
  TlsFiles files;
  std::string fingerprint;  // SHA-256 of the certificate (DER), "AB:CD:...", as browsers show it
  bool made = false;        // made by this start (a new fingerprint)
};

// Where the self-made certificate and key live: DATA_DIR/tls/.
TlsFiles self_made_tls_files(const std::filesystem::path& data_dir);

// The config's files when it names them, checked: each a readable PEM file
// (an error names the file), the key the certificate's. Otherwise the
// self-made pair under DATA_DIR/tls/: made at first start (EC P-256,
// self-signed, valid 10 years, written 0600 by the durable write), its names
// `host` (and every local address when it is 0.0.0.0 or ::), 127.0.0.1, ::1,
// localhost and the host name; made anew (a new fingerprint) when it does not
// name `host` or cannot be read.
Result<TlsIdentity> prepare_tls_identity(const TlsFiles& configured, const std::filesystem::path& data_dir,
                                         const std::string& host);

}  // namespace wood3d::daemon
