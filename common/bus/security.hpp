// DDS Security (OMG DDS Security 1.1, both vendors' builtin plugins: PKI-DH authentication,
// signed governance and permissions, AES-GCM-GMAC encryption) from a folder that
// deploy/make-security.sh makes:
//   DIR/ca.pem  DIR/governance.p7s  DIR/identities/NAME/{cert.pem,key.pem,permissions.p7s}
// A participant with BusConfig::security_dir set joins only secured participants of the same CA;
// what its identity may publish and subscribe is in its permissions (docs/security.md).
#pragma once

#include <string>

namespace hipode::bus {

struct BusConfig;

struct SecurityFiles {
  std::string identity;          // NAME (also the certificate's CN)
  std::string identity_ca;       // absolute paths
  std::string identity_certificate;
  std::string private_key;
  std::string permissions_ca;
  std::string governance;
  std::string permissions;
};

// The files of config's identity (BusConfig::identity, else its participant name with '/' as
// '.'), checked as the vendors will (certificate chain and dates, key, signatures of governance
// and permissions); throws BusError naming the file, the reason and what to do. Checked here
// because Fast DDS reports most of these as "initialization error".
SecurityFiles security_files(const BusConfig& config);

// The identity name a participant name maps to ("augment/shard0" -> "augment.shard0").
std::string identity_name(const std::string& participant_name);
// config's identity: BusConfig::identity, else identity_name(participant_name).
std::string identity_of(const BusConfig& config);

// "file://" + path (an absolute path: "file:///..."), as both vendors' plugins want them.
std::string file_uri(const std::string& path);

}  // namespace hipode::bus
