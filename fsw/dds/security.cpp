#include "calib/dds/security.hpp"

#include <climits>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include <dds/security/dds_security_api_defs.h>
#include <openssl/crypto.h>

// Absolute file names of Cyclone's builtin plugins (from CMake's
// $<TARGET_FILE:CycloneDDS::dds_security_*>): they are off the default library
// path, and Cyclone adds lib/.so only to a bare name.
#ifndef CALIB_DDS_SECURITY_AUTH_LIB
#error "CALIB_DDS_SECURITY_AUTH_LIB must name Cyclone's authentication plugin (fsw/dds/CMakeLists.txt)"
#endif

namespace calib::dds {

namespace {

struct Plugin {
  const char* path_prop;
  const char* init_prop;
  const char* init;
  const char* finalize_prop;
  const char* finalize;
  const char* file;
};
constexpr Plugin kPlugins[] = {
    {DDS_SEC_PROP_AUTH_LIBRARY_PATH, DDS_SEC_PROP_AUTH_LIBRARY_INIT, "init_authentication",
     DDS_SEC_PROP_AUTH_LIBRARY_FINALIZE, "finalize_authentication", CALIB_DDS_SECURITY_AUTH_LIB},
    {DDS_SEC_PROP_CRYPTO_LIBRARY_PATH, DDS_SEC_PROP_CRYPTO_LIBRARY_INIT, "init_crypto",
     DDS_SEC_PROP_CRYPTO_LIBRARY_FINALIZE, "finalize_crypto", CALIB_DDS_SECURITY_CRYPTO_LIB},
    {DDS_SEC_PROP_ACCESS_LIBRARY_PATH, DDS_SEC_PROP_ACCESS_LIBRARY_INIT, "init_access_control",
     DDS_SEC_PROP_ACCESS_LIBRARY_FINALIZE, "finalize_access_control", CALIB_DDS_SECURITY_AC_LIB},
};

// Each file of a PKI: its property, and where it is (shared, or in the role's directory).
struct FileSpec {
  const char* prop;
  const char* name;
  bool per_role;
  const char* what;
};
constexpr FileSpec kFiles[SecurityFiles::kCount] = {
    {DDS_SEC_PROP_AUTH_IDENTITY_CA, "identity_ca.pem", false, "identity CA certificate"},
    {DDS_SEC_PROP_AUTH_IDENTITY_CERT, "cert.pem", true, "identity certificate"},
    {DDS_SEC_PROP_AUTH_PRIV_KEY, "key.pem", true, "private key"},
    {DDS_SEC_PROP_ACCESS_PERMISSIONS_CA, "permissions_ca.pem", false, "permissions CA certificate"},
    {DDS_SEC_PROP_ACCESS_GOVERNANCE, "governance.p7s", false, "signed governance"},
    {DDS_SEC_PROP_ACCESS_PERMISSIONS, "permissions.p7s", true, "signed permissions"},
};

// Cyclone takes a file as a "file:" URI.
constexpr std::size_t kMaxUri = SecurityFiles::kMaxPath + 8;

// The participant QoS of `files` (nullptr if Cyclone cannot allocate it).
dds_qos_t* security_qos(const SecurityFiles& files) {
  dds_qos_t* q = dds_create_qos();
  if (q == nullptr) return nullptr;
  for (const Plugin& p : kPlugins) {
    dds_qset_prop(q, p.path_prop, p.file);
    dds_qset_prop(q, p.init_prop, p.init);
    dds_qset_prop(q, p.finalize_prop, p.finalize);
  }
  char uri[kMaxUri];
  for (int i = 0; i < SecurityFiles::kCount; ++i) {
    (void)std::snprintf(uri, sizeof uri, "file:%s", files.path[i]);
    dds_qset_prop(q, kFiles[i].prop, uri);
  }
  return q;
}

void print_file_error(const SecurityIdentity& id, SecurityError e, const SecurityFiles& files,
                      SecurityFiles::Index bad) {
  if (e == SecurityError::kNoDirectory) {
    std::fprintf(stderr, "calib DDS security: role '%s': %s: %s\n", role_name(id.role), id.dir, to_string(e));
    return;
  }
  std::fprintf(stderr, "calib DDS security: role '%s', %s %s: %s\n", role_name(id.role), security_file_what(bad),
               files.path[bad], to_string(e));
}

void print_refusal(const SecurityIdentity& id, dds_return_t rc, const SecurityFiles& files) {
  std::fprintf(stderr,
               "calib DDS security: role '%s': DDS Security refused the participant (%s); Cyclone's log line above "
               "names the failed check. Files: identity CA %s, identity certificate %s, private key %s, "
               "permissions CA %s, governance %s, permissions %s\n",
               role_name(id.role), dds_strretcode(rc), files.path[SecurityFiles::kIdentityCa],
               files.path[SecurityFiles::kCertificate], files.path[SecurityFiles::kPrivateKey],
               files.path[SecurityFiles::kPermissionsCa], files.path[SecurityFiles::kGovernance],
               files.path[SecurityFiles::kPermissions]);
}

}  // namespace

const char* role_name(SecurityRole role) {
  switch (role) {
    case SecurityRole::kSim: return "sim";
    case SecurityRole::kTask: return "task";
    case SecurityRole::kOperator: return "operator";
    case SecurityRole::kMonitor: return "monitor";
  }
  return "unknown";
}

const char* security_dir_from_env() {
  const char* d = std::getenv(kSecurityEnv);
  return d != nullptr && d[0] != '\0' ? d : nullptr;
}

const char* security_file_what(SecurityFiles::Index i) { return i < SecurityFiles::kCount ? kFiles[i].what : "file"; }

const char* to_string(SecurityError e) {
  switch (e) {
    case SecurityError::kOk: return "ok";
    case SecurityError::kNoDirectory: return "PKI directory not found";
    case SecurityError::kPathTooLong: return "path too long";
    case SecurityError::kUnreadable: return "cannot be read";
    case SecurityError::kPluginMissing: return "Cyclone DDS Security plugin not installed";
    case SecurityError::kQos: return "cannot create the participant QoS";
    case SecurityError::kRefused: return "refused by DDS Security";
  }
  return "unknown";
}

SecurityError resolve_security_files(const SecurityIdentity& id, SecurityFiles& out, SecurityFiles::Index& bad) {
  bad = SecurityFiles::kIdentityCa;
  char dir[PATH_MAX];
  if (!id.enabled() || realpath(id.dir, dir) == nullptr) return SecurityError::kNoDirectory;
  for (int i = 0; i < SecurityFiles::kCount; ++i) {
    const FileSpec& f = kFiles[i];
    const int n = f.per_role ? std::snprintf(out.path[i], SecurityFiles::kMaxPath, "%s/%s/%s", dir, role_name(id.role), f.name)
                             : std::snprintf(out.path[i], SecurityFiles::kMaxPath, "%s/%s", dir, f.name);
    bad = static_cast<SecurityFiles::Index>(i);
    if (n < 0 || static_cast<std::size_t>(n) >= SecurityFiles::kMaxPath) return SecurityError::kPathTooLong;
    if (access(out.path[i], R_OK) != 0) return SecurityError::kUnreadable;
  }
  return SecurityError::kOk;
}

dds_return_t create_participant(dds_domainid_t domain, const SecurityIdentity& id, Participant& out) {
  if (!id.enabled()) {
    out = Participant(domain);
    return out.error();
  }
  SecurityFiles files;
  SecurityFiles::Index bad = SecurityFiles::kIdentityCa;
  const SecurityError e = resolve_security_files(id, files, bad);
  if (e != SecurityError::kOk) {
    print_file_error(id, e, files, bad);
    out = Participant();
    return DDS_RETCODE_BAD_PARAMETER;
  }
  for (const Plugin& p : kPlugins) {
    if (access(p.file, R_OK) != 0) {
      std::fprintf(stderr, "calib DDS security: %s: %s\n", p.file, to_string(SecurityError::kPluginMissing));
      out = Participant();
      return DDS_RETCODE_PRECONDITION_NOT_MET;
    }
  }
  // Cyclone's plugins use OpenSSL from their threads until the participant is
  // deleted, which for calib-task's static node is after main returns; by
  // default OpenSSL frees its locks in an atexit handler registered at its
  // first use, i.e. before that deletion, and the plugins then crash. This
  // must run before the plugins first touch OpenSSL.
  if (OPENSSL_init_crypto(OPENSSL_INIT_NO_ATEXIT, nullptr) != 1) {
    std::fprintf(stderr, "calib DDS security: OpenSSL initialisation failed\n");
    out = Participant();
    return DDS_RETCODE_ERROR;
  }
  dds_qos_t* q = security_qos(files);
  if (q == nullptr) {
    std::fprintf(stderr, "calib DDS security: %s\n", to_string(SecurityError::kQos));
    out = Participant();
    return DDS_RETCODE_OUT_OF_RESOURCES;
  }
  out = Participant(domain, q);
  dds_delete_qos(q);
  if (!out.ok()) print_refusal(id, out.error(), files);
  return out.error();
}

}  // namespace calib::dds
