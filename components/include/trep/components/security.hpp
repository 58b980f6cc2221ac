#pragma once
// DDS Security (Fast DDS's built-in PKI-DH, Access-Permissions and AES-GCM-GMAC plugins) for one
// participant, from a directory made by deploy/security/make_security.sh.
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include <string>

namespace trep::dds {

// The files of `identity` (a role, e.g. trep_controller) in `dir`.
struct SecurityFiles {
  std::string identity_ca, certificate, private_key;  // authentication
  std::string permissions_ca, governance, permissions;  // access control (signed S/MIME documents)
};
SecurityFiles security_files(const std::string& dir, const std::string& identity);

// TREP_SECURITY_DIR, or "" (security off).
std::string security_dir_from_env();

// Checks what Fast DDS would refuse with a log line nobody reads: a missing file, a certificate not
// signed by the identity CA, not yet valid or expired, a key that is not the certificate's, a
// document not signed by the permissions CA. Throws std::runtime_error naming the file and why.
void check_security_files(const SecurityFiles& files, const std::string& identity);

// Turns the plugins on in `qos` with `files` (checked first).
void enable_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const SecurityFiles& files,
                     const std::string& identity);

}  // namespace trep::dds
