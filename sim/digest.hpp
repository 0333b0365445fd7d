#pragma once
// SHA-256 (FIPS 180-4) of a byte string, as 64 lower-case hex digits: the
// identity of a scenario file in every report (ground/provenance.hpp). A
// cryptographic hash, not a checksum: two files with the same digest are taken
// to be the same file. OpenSSL's libcrypto computes it (already linked by the
// DDS layer for DDS Security), so the project carries no hash of its own.
#include <string>
#include <string_view>

namespace calib::sim {

std::string sha256_hex(std::string_view bytes);

}  // namespace calib::sim
