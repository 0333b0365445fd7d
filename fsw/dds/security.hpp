#pragma once
// The DDS Security profile of the rig (docs/security.md): a participant gets
// its role's identity, permissions and the shared governance as participant
// QoS properties (dds.sec.*), not through the Cyclone config file, so that
// every process shares the one loopback config and names its own role. (One
// process cannot hold two roles: Cyclone 0.10's access control keeps one
// permissions document per process, so calib-sim's `operator` participant runs
// in a child process, sim/dds/operator_process.hpp.)
//
// A PKI directory has the layout of tools/security/make_test_pki.sh:
//   DIR/identity_ca.pem  DIR/permissions_ca.pem  DIR/governance.p7s
//   DIR/<role>/cert.pem  DIR/<role>/key.pem      DIR/<role>/permissions.p7s
// A project with its own CA replaces these files (docs/security.md).
//
// Flight rules: no exceptions; the paths live in fixed buffers; Cyclone's QoS
// object is the only heap, and only while the participant is created (init).
#include <cstddef>
#include <cstdint>

#include <dds/dds.h>
#include "calib/dds/entities.hpp"

namespace calib::dds {

// Who a participant is; each role has its own certificate and permissions.
enum class SecurityRole : std::uint8_t {
  kSim,       // writes sensors, ticks, truth; reads acks and health
  kTask,      // writes estimate, health, acks; reads sensors, ticks, config, catalogue
  kOperator,  // the only writer of the run set-up: config and catalogue
  kMonitor,   // reads estimate, health, acks, truth; writes nothing
};
// "sim", "task", "operator", "monitor": also the role's directory in the PKI.
const char* role_name(SecurityRole role);

// The environment variable that is the default of every process's --security.
inline constexpr const char* kSecurityEnv = "CALIB_DDS_SECURITY";
// $CALIB_DDS_SECURITY, or nullptr when it is unset or empty.
const char* security_dir_from_env();

// A participant's security: a PKI directory and a role. No directory (nullptr
// or "") is the plain, unauthenticated profile.
struct SecurityIdentity {
  const char* dir{nullptr};
  SecurityRole role{SecurityRole::kTask};
  [[nodiscard]] bool enabled() const { return dir != nullptr && dir[0] != '\0'; }
};

// The files one participant's security is made of, as absolute paths.
struct SecurityFiles {
  enum Index : std::uint8_t { kIdentityCa, kCertificate, kPrivateKey, kPermissionsCa, kGovernance, kPermissions, kCount };
  static constexpr std::size_t kMaxPath = 1024;
  char path[kCount][kMaxPath]{};
};
// What each file is, for messages ("identity certificate", ...).
const char* security_file_what(SecurityFiles::Index i);

enum class SecurityError : std::uint8_t {
  kOk,
  kNoDirectory,     // the PKI directory does not exist
  kPathTooLong,     // a path does not fit SecurityFiles::kMaxPath
  kUnreadable,      // a file of the PKI cannot be read
  kPluginMissing,   // a Cyclone security plugin library is not installed
  kQos,             // Cyclone's QoS object could not be created
  kRefused,         // Cyclone refused the participant (authentication or access control)
};
const char* to_string(SecurityError e);

// The files of `id` (which must be enabled()). On kUnreadable / kPathTooLong,
// `bad` is the file concerned. No message printed.
SecurityError resolve_security_files(const SecurityIdentity& id, SecurityFiles& out, SecurityFiles::Index& bad);

// Creates `out` on `domain`: plain if !id.enabled(), otherwise with id's
// role's identity. On failure prints one line to stderr saying which file or
// which check (Cyclone's own log line above it names the failed check of a
// refused participant) and returns the error (out is then not ok()).
dds_return_t create_participant(dds_domainid_t domain, const SecurityIdentity& id, Participant& out);

}  // namespace calib::dds
