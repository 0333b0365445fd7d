#pragma once
// Every process of the rig runs Cyclone with the repository's loopback-only
// configuration (config/cyclonedds.xml): ensure_cyclone_config() sets
// CYCLONEDDS_URI to it unless the user has set CYCLONEDDS_URI already. Call it
// before the first DDS entity is created (Cyclone reads the variable when the
// domain is created). The file is found relative to the program
// (calib::config_dir(): PREFIX/share/calib/config when installed, the source
// tree's config/ when run from a build directory).
//
// A process must not start on a configuration it cannot read. Cyclone refuses
// a missing file only as a bare participant-creation failure, and it takes a
// directory or an empty file silently with its defaults (every interface,
// multicast), which would put the rig on the machine's real network. Every
// calib-* program therefore refuses to start, naming the file, when
// cyclone_config_error() is not null.
#include <cstddef>

namespace calib::dds {

// Absolute path of the project's loopback configuration file.
const char* repo_cyclone_config_path();

// Sets CYCLONEDDS_URI=file://<repo config> if unset or empty; returns the value
// in effect afterwards (never null). No heap.
const char* ensure_cyclone_config();

// True if CYCLONEDDS_URI was already set by the user when ensure_cyclone_config() ran.
bool cyclone_config_from_user();

// Null when every file the current CYCLONEDDS_URI names is a readable, non-empty
// regular file; otherwise why not (static storage, overwritten by the next call).
// A file marked "calib:network-namespace-only" in its first 4 kB (the two-host
// rig test's profile) is refused in the machine's own network namespace.
// Items of the comma-separated list that are inline XML ("<...") are not files;
// items with "${" are left to Cyclone's own expansion and not checked.
const char* cyclone_config_error();

// The check of one list, for tests: true if readable, else false with the
// reason in why[0..why_size).
bool check_cyclone_uri(const char* uri, char* why, std::size_t why_size);

}  // namespace calib::dds
