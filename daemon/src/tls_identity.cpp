// SPDX-License-Identifier: AGPL-3.0-or-later
// The one adapter to OpenSSL's C API: every handle has one owner (a
// unique_ptr with OpenSSL's free function), errors become Status with
// OpenSSL's own words, and files are written by base's durable write.
#include "tls_identity.h"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <unistd.h>

#include <memory>
#include <set>

#include "wood3d/base/file_util.h"
#include "wood3d/base/log.h"

namespace wood3d::daemon {

namespace fs = std::filesystem;

namespace {

template <auto Free>
struct Freer {
  template <class T>
  void operator()(T* p) const {
    Free(p);
  }
};
using Bio = std::unique_ptr<BIO, Freer<BIO_free>>;
using Cert = std::unique_ptr<X509, Freer<X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Freer<EVP_PKEY_free>>;
using Extension = std::unique_ptr<X509_EXTENSION, Freer<X509_EXTENSION_free>>;

constexpr long kValidSeconds = 10L * 365 * 24 * 3600;

// OpenSSL's queued reason (and the queue emptied), for a message.
std::string openssl_reason() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "no reason given";
  char buffer[256];
  ERR_error_string_n(e, buffer, sizeof buffer);
  return buffer;
}

Bio memory_of(const std::string& text) { return Bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size()))); }

std::string text_of(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  return n > 0 ? std::string(data, static_cast<std::size_t>(n)) : std::string();
}

Result<Cert> read_certificate(const fs::path& path, const std::string& key_name) {
  Result<std::string> text = read_file(path, 1 << 20);
  if (!text.is_ok()) return text.status().with_context(key_name);
  Bio bio = memory_of(*text);
  Cert cert(bio ? PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!cert) return invalid_argument(key_name + " " + path.string() + ": not a PEM certificate (" + openssl_reason() + ")");
  return cert;
}

Result<Key> read_key(const fs::path& path, const std::string& key_name) {
  Result<std::string> text = read_file(path, 1 << 20);
  if (!text.is_ok()) return text.status().with_context(key_name);
  Bio bio = memory_of(*text);
  Key key(bio ? PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!key)
    return invalid_argument(key_name + " " + path.string() + ": not an unencrypted PEM private key (" + openssl_reason() + ")");
  return key;
}

std::string fingerprint_of(X509* cert) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (X509_digest(cert, EVP_sha256(), md, &n) != 1) return {};
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned int i = 0; i < n; ++i) {
    if (i > 0) out += ':';
    out += hex[md[i] >> 4];
    out += hex[md[i] & 15];
  }
  return out;
}

// 0.0.0.0 or ::: every local address.
bool is_unspecified(const std::string& host) { return host == "0.0.0.0" || host == "::"; }

bool is_ip_literal(const std::string& host) {
  unsigned char buffer[sizeof(in6_addr)];
  return inet_pton(AF_INET, host.c_str(), buffer) == 1 || inet_pton(AF_INET6, host.c_str(), buffer) == 1;
}

// Whether `cert` names `host` (an address or a DNS name).
bool names_host(X509* cert, const std::string& host) {
  if (is_ip_literal(host)) return X509_check_ip_asc(cert, host.c_str(), 0) == 1;
  return X509_check_host(cert, host.c_str(), host.size(), 0, nullptr) == 1;
}

// "IP:...,DNS:..." for the certificate's subjectAltName.
std::string alt_names(const std::string& host) {
  std::set<std::string> ips = {"127.0.0.1", "::1"};
  std::set<std::string> dns = {"localhost"};
  if (is_unspecified(host)) {
    ips.insert(host);  // the URL in control.json, which wood3d ctl connects to
    ifaddrs* list = nullptr;
    if (getifaddrs(&list) == 0) {
      for (ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
        if (a->ifa_addr == nullptr) continue;
        char text[INET6_ADDRSTRLEN] = {};
        if (a->ifa_addr->sa_family == AF_INET)
          inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(a->ifa_addr)->sin_addr, text, sizeof text);
        else if (a->ifa_addr->sa_family == AF_INET6)
          inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(a->ifa_addr)->sin6_addr, text, sizeof text);
        if (text[0] != '\0') ips.insert(text);
      }
      freeifaddrs(list);
    }
  } else if (is_ip_literal(host)) {
    ips.insert(host);
  } else {
    dns.insert(host);
  }
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) == 0 && name[0] != '\0') dns.insert(name);
  std::string out;
  for (const std::string& ip : ips) out += (out.empty() ? "IP:" : ",IP:") + ip;
  for (const std::string& d : dns) out += ",DNS:" + d;
  return out;
}

Status add_extension(X509* cert, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, cert, cert, nullptr, nullptr, 0);
  Extension ext(X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str()));
  if (!ext || X509_add_ext(cert, ext.get(), -1) != 1)
    return internal_error("TLS certificate extension " + value + ": " + openssl_reason());
  return Status::ok();
}

// A self-signed server certificate for `key`: CN wood3dd, a random serial,
// valid from now for 10 years, an end entity (not a CA) for TLS servers.
Result<Cert> self_signed(EVP_PKEY* key, const std::string& host) {
  Cert cert(X509_new());
  unsigned char serial[16];
  if (!cert || RAND_bytes(serial, sizeof serial) != 1) return internal_error("TLS certificate: " + openssl_reason());
  serial[0] &= 0x7f;  // positive
  std::unique_ptr<BIGNUM, Freer<BN_free>> bn(BN_bin2bn(serial, sizeof serial, nullptr));
  X509_NAME* name = X509_get_subject_name(cert.get());  // owned by cert
  const bool ok = bn && X509_set_version(cert.get(), 2) == 1 && BN_to_ASN1_INTEGER(bn.get(), X509_get_serialNumber(cert.get())) &&
                  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -3600) && X509_gmtime_adj(X509_getm_notAfter(cert.get()), kValidSeconds) &&
                  X509_set_pubkey(cert.get(), key) == 1 &&
                  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("wood3dd"), -1, -1, 0) == 1 &&
                  X509_set_issuer_name(cert.get(), name) == 1;
  if (!ok) return internal_error("TLS certificate: " + openssl_reason());
  WOOD3D_RETURN_IF_ERROR(add_extension(cert.get(), NID_basic_constraints, "critical,CA:FALSE"));
  WOOD3D_RETURN_IF_ERROR(add_extension(cert.get(), NID_key_usage, "critical,digitalSignature"));
  WOOD3D_RETURN_IF_ERROR(add_extension(cert.get(), NID_ext_key_usage, "serverAuth"));
  WOOD3D_RETURN_IF_ERROR(add_extension(cert.get(), NID_subject_alt_name, alt_names(host)));
  if (X509_sign(cert.get(), key, EVP_sha256()) <= 0) return internal_error("TLS certificate signature: " + openssl_reason());
  return cert;
}

// Makes the pair and writes it: the key first, each written whole and
// renamed, mode 0600 from the start.
Result<TlsIdentity> make_identity(const TlsFiles& files, const std::string& host) {
  Key key(EVP_PKEY_Q_keygen(nullptr, nullptr, "EC", "P-256"));
  if (!key) return internal_error("TLS key (EC P-256): " + openssl_reason());
  Result<Cert> cert = self_signed(key.get(), host);
  if (!cert.is_ok()) return cert.status();
  Bio key_pem(BIO_new(BIO_s_mem()));
  Bio cert_pem(BIO_new(BIO_s_mem()));
  if (!key_pem || !cert_pem || PEM_write_bio_PrivateKey(key_pem.get(), key.get(), nullptr, nullptr, 0, nullptr, nullptr) != 1 ||
      PEM_write_bio_X509(cert_pem.get(), cert->get()) != 1)
    return internal_error("TLS identity to PEM: " + openssl_reason());
  std::error_code ec;
  fs::create_directories(files.key.parent_path(), ec);
  if (ec) return io_error("create " + files.key.parent_path().string() + ": " + ec.message());
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(files.key, text_of(key_pem.get()), 0600).with_context("TLS key"));
  WOOD3D_RETURN_IF_ERROR(write_file_atomically(files.certificate, text_of(cert_pem.get()), 0600).with_context("TLS certificate"));
  return TlsIdentity{files, fingerprint_of(cert->get()), true};
}

// Reads a pair and checks that the key is the certificate's.
Result<TlsIdentity> load_identity(const TlsFiles& files, const std::string& host, bool* names) {
  Result<Cert> cert = read_certificate(files.certificate, "[control] tls_certificate");
  if (!cert.is_ok()) return cert.status();
  Result<Key> key = read_key(files.key, "[control] tls_key");
  if (!key.is_ok()) return key.status();
  if (X509_check_private_key(cert->get(), key->get()) != 1)
    return invalid_argument("[control] tls_key " + files.key.string() + ": not the key of tls_certificate " +
                            files.certificate.string() + " (" + openssl_reason() + ")");
  *names = names_host(cert->get(), host);
  return TlsIdentity{files, fingerprint_of(cert->get()), false};
}

}  // namespace

TlsFiles self_made_tls_files(const fs::path& data_dir) {
  return {data_dir / "tls" / "certificate.pem", data_dir / "tls" / "key.pem"};
}

Result<TlsIdentity> prepare_tls_identity(const TlsFiles& configured, const fs::path& data_dir, const std::string& host) {
  bool names = false;
  if (!configured.empty()) {
    Result<TlsIdentity> id = load_identity(configured, host, &names);
    if (id.is_ok() && !names)
      log_warning("control", "[control] tls_certificate " + configured.certificate.string() + " does not name " + host +
                                 ": clients that check the name will refuse it");
    return id;
  }
  const TlsFiles own = self_made_tls_files(data_dir);
  std::error_code ec;
  if (fs::exists(own.certificate, ec) || fs::exists(own.key, ec)) {
    Result<TlsIdentity> id = load_identity(own, host, &names);
    if (id.is_ok() && names) return id;
    log_warning("control", "the TLS certificate in " + own.certificate.parent_path().string() +
                               (id.is_ok() ? " does not name " + host : " is unusable (" + id.status().message() + ")") +
                               ": a new one is made (a new fingerprint)");
  }
  return make_identity(own, host);
}

}  // namespace wood3d::daemon
