#include "trep/components/security.hpp"

#include <fmt/format.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <stdexcept>

namespace trep::dds {

namespace {

template <class T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using X509Ptr = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using StorePtr = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreContextPtr = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using KeyPtr = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using BioPtr = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Pkcs7Ptr = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

std::string openssl_error() {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code == 0) return "unreadable";
  char text[256];
  ERR_error_string_n(code, text, sizeof text);
  return text;
}

BioPtr open_file(const std::string& file, const std::string& what) {
  if (!std::filesystem::is_regular_file(file))
    throw std::runtime_error(fmt::format("DDS Security: {} {} does not exist (deploy/security/make_security.sh makes it)", what, file));
  BioPtr bio(BIO_new_file(file.c_str(), "r"));
  if (!bio) throw std::runtime_error(fmt::format("DDS Security: cannot open {} {}: {}", what, file, openssl_error()));
  return bio;
}

X509Ptr read_certificate(const std::string& file, const std::string& what) {
  BioPtr bio = open_file(file, what);
  X509Ptr cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) throw std::runtime_error(fmt::format("DDS Security: {} {} is not a PEM certificate: {}", what, file, openssl_error()));
  return cert;
}

StorePtr store_of(const std::string& ca_file, const std::string& what) {
  StorePtr store(X509_STORE_new());
  X509Ptr ca = read_certificate(ca_file, what);
  if (!store || X509_STORE_add_cert(store.get(), ca.get()) != 1)
    throw std::runtime_error(fmt::format("DDS Security: cannot use {} {}: {}", what, ca_file, openssl_error()));
  return store;
}

void check_certificate(const SecurityFiles& files, const std::string& identity) {
  X509Ptr cert = read_certificate(files.certificate, "identity certificate of " + identity);
  StorePtr store = store_of(files.identity_ca, "identity CA");
  StoreContextPtr context(X509_STORE_CTX_new());
  if (!context || X509_STORE_CTX_init(context.get(), store.get(), cert.get(), nullptr) != 1)
    throw std::runtime_error("DDS Security: cannot set up certificate verification: " + openssl_error());
  if (X509_verify_cert(context.get()) != 1) {
    const int error = X509_STORE_CTX_get_error(context.get());
    std::string detail = X509_verify_cert_error_string(error);
    if (error == X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT_LOCALLY || error == X509_V_ERR_CERT_SIGNATURE_FAILURE)
      detail += fmt::format(" (it is not signed by the identity CA {})", files.identity_ca);
    throw std::runtime_error(fmt::format("DDS Security: the identity certificate of {} ({}) is refused: {}", identity,
                                         files.certificate, detail));
  }
  BioPtr key_bio = open_file(files.private_key, "private key of " + identity);
  KeyPtr key(PEM_read_bio_PrivateKey(key_bio.get(), nullptr, nullptr, nullptr));
  if (!key) throw std::runtime_error(fmt::format("DDS Security: private key {} is unreadable: {}", files.private_key, openssl_error()));
  if (X509_check_private_key(cert.get(), key.get()) != 1)
    throw std::runtime_error(fmt::format("DDS Security: private key {} is not the key of certificate {}", files.private_key,
                                         files.certificate));
}

void check_signed_document(const std::string& file, const std::string& ca_file, const std::string& what) {
  BioPtr bio = open_file(file, what);
  BIO* content = nullptr;
  Pkcs7Ptr signed_document(SMIME_read_PKCS7(bio.get(), &content));
  BioPtr content_owner(content);
  if (!signed_document)
    throw std::runtime_error(fmt::format("DDS Security: {} {} is not an S/MIME signed document: {}", what, file, openssl_error()));
  StorePtr store = store_of(ca_file, "permissions CA");
  // PKCS7_TEXT: the signed content carries a text/plain header, as `openssl smime -sign -text` writes it.
  BioPtr out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(signed_document.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1)
    throw std::runtime_error(fmt::format("DDS Security: {} {} is refused: its signature does not verify against the "
                                         "permissions CA {} ({})", what, file, ca_file, openssl_error()));
}

}  // namespace

SecurityFiles security_files(const std::string& dir, const std::string& identity) {
  const std::filesystem::path d(dir), id = d / identity;
  return {(d / "identity_ca.pem").string(),    (id / "cert.pem").string(),      (id / "key.pem").string(),
          (d / "permissions_ca.pem").string(), (d / "governance.p7s").string(), (id / "permissions.p7s").string()};
}

std::string security_dir_from_env() {
  const char* dir = std::getenv("TREP_SECURITY_DIR");
  return dir == nullptr ? "" : dir;
}

void check_security_files(const SecurityFiles& files, const std::string& identity) {
  check_certificate(files, identity);
  check_signed_document(files.governance, files.permissions_ca, "governance document");
  check_signed_document(files.permissions, files.permissions_ca, "permissions document of " + identity);
}

void enable_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const SecurityFiles& files,
                     const std::string& identity) {
  check_security_files(files, identity);
  auto& properties = qos.properties().properties();
  const auto uri = [](const std::string& file) { return "file://" + std::filesystem::absolute(file).string(); };
  properties.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  properties.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", uri(files.identity_ca));
  properties.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(files.certificate));
  properties.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", uri(files.private_key));
  properties.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  properties.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(files.permissions_ca));
  properties.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", uri(files.governance));
  properties.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", uri(files.permissions));
  properties.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace trep::dds
