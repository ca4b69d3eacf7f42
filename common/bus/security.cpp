#include "bus/security.hpp"

#include <openssl/crypto.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "bus/bus.hpp"

namespace hipode::bus {
namespace {

template <class T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using BioPtr = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using X509Ptr = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using KeyPtr = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using StorePtr = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreCtxPtr = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7Ptr = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

// OpenSSL's queued errors as one line (and the queue emptied).
std::string openssl_errors() {
  std::string text;
  while (const unsigned long code = ERR_get_error()) {
    char buffer[256];
    ERR_error_string_n(code, buffer, sizeof buffer);
    text += (text.empty() ? "" : "; ") + std::string(buffer);
  }
  return text.empty() ? "no reason given" : text;
}

BioPtr open_file(const std::string& path) {
  BioPtr bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) throw BusError("security: cannot read " + path);
  return bio;
}

X509Ptr read_certificate(const std::string& path) {
  X509Ptr cert(PEM_read_bio_X509(open_file(path).get(), nullptr, nullptr, nullptr));
  if (!cert) throw BusError("security: " + path + " is not a PEM certificate (" + openssl_errors() + ")");
  return cert;
}

// The checks both vendors make when a participant is created, made first so that the error
// names the file and the reason (Fast DDS reports most of them as "initialization error").
void check_files(const SecurityFiles& files) {
  ERR_clear_error();
  const X509Ptr ca = read_certificate(files.identity_ca);
  StorePtr store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca.get());

  const X509Ptr cert = read_certificate(files.identity_certificate);
  StoreCtxPtr context(X509_STORE_CTX_new());
  X509_STORE_CTX_init(context.get(), store.get(), cert.get(), nullptr);
  if (X509_verify_cert(context.get()) != 1)
    throw BusError("security: identity '" + files.identity + "': certificate " + files.identity_certificate +
                   " is not valid under " + files.identity_ca + ": " +
                   X509_verify_cert_error_string(X509_STORE_CTX_get_error(context.get())) +
                   " (deploy/make-security.sh issues a new one)");

  const KeyPtr key(PEM_read_bio_PrivateKey(open_file(files.private_key).get(), nullptr, nullptr, nullptr));
  if (!key) throw BusError("security: " + files.private_key + " is not a PEM private key (" + openssl_errors() + ")");
  if (X509_check_private_key(cert.get(), key.get()) != 1)
    throw BusError("security: identity '" + files.identity + "': " + files.private_key +
                   " is not the key of its certificate " + files.identity_certificate);

  for (const std::string& document : {files.governance, files.permissions}) {
    BIO* content = nullptr;
    const Pkcs7Ptr signed_document(SMIME_read_PKCS7(open_file(document).get(), &content));
    const BioPtr content_owner(content);
    if (!signed_document)
      throw BusError("security: " + document + " is not an S/MIME signed document (" + openssl_errors() + ")");
    const BioPtr sink(BIO_new(BIO_s_null()));
    if (PKCS7_verify(signed_document.get(), nullptr, store.get(), content, sink.get(), PKCS7_TEXT) != 1)
      throw BusError("security: the signature of " + document + " does not verify under " + files.permissions_ca +
                     " (changed after signing, or signed by another CA): " + openssl_errors());
  }
}

}  // namespace

std::string identity_name(const std::string& participant_name) {
  std::string name = participant_name;
  for (char& c : name)
    if (c == '/') c = '.';
  return name;
}

std::string identity_of(const BusConfig& config) {
  return config.identity.empty() ? identity_name(config.participant_name) : config.identity;
}

SecurityFiles security_files(const BusConfig& config) {
  namespace fs = std::filesystem;
  // OpenSSL must not clean itself up at exit: its atexit handler runs while Cyclone DDS's threads
  // still decrypt (the domain lives until the library unloads), and they crash on the freed locks.
  // Only the first initialization's options count, so this comes before any vendor's plugin runs.
  OPENSSL_init_crypto(OPENSSL_INIT_NO_ATEXIT, nullptr);
  std::error_code error;
  const fs::path dir = fs::absolute(config.security_dir, error);
  if (config.security_dir.empty() || error) throw BusError("security: no folder given");
  if (!fs::is_directory(dir))
    throw BusError("security: " + dir.string() + " is not a folder (make one with deploy/make-security.sh " +
                   config.security_dir + " NAME=ROLE...)");
  SecurityFiles files;
  files.identity = identity_of(config);
  const fs::path own = dir / "identities" / files.identity;
  const auto need = [&](const fs::path& path, const std::string& what) {
    if (!fs::is_regular_file(path))
      throw BusError("security: " + what + " " + path.string() + " is missing (deploy/make-security.sh " +
                     config.security_dir + " " + files.identity + "=ROLE makes it)");
    return path.string();
  };
  files.identity_ca = need(dir / "ca.pem", "the CA certificate");
  files.permissions_ca = files.identity_ca;
  files.governance = need(dir / "governance.p7s", "the signed governance");
  files.identity_certificate = need(own / "cert.pem", "identity '" + files.identity + "': certificate");
  files.private_key = need(own / "key.pem", "identity '" + files.identity + "': private key");
  files.permissions = need(own / "permissions.p7s", "identity '" + files.identity + "': signed permissions");
  // HIPODE_SECURITY_VENDOR_CHECKS_ONLY=1: tests show the vendors refuse bad files by themselves.
  const char* vendor_only = std::getenv("HIPODE_SECURITY_VENDOR_CHECKS_ONLY");
  if (!(vendor_only && std::string(vendor_only) == "1")) check_files(files);
  return files;
}

std::string file_uri(const std::string& path) { return "file://" + path; }  // Fast DDS wants "file://"

}  // namespace hipode::bus
