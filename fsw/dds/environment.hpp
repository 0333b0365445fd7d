#pragma once
// Every process of the rig runs Cyclone with the repository's loopback-only
// configuration (config/cyclonedds.xml): ensure_cyclone_config() sets
// CYCLONEDDS_URI to it unless the user has set CYCLONEDDS_URI already. Call it
// before the first DDS entity is created (Cyclone reads the variable when the
// domain is created). The file is found relative to the program
// (calib::config_dir(): PREFIX/share/calib/config when installed, the source
// tree's config/ when run from a build directory).
namespace calib::dds {

// Absolute path of the project's loopback configuration file.
const char* repo_cyclone_config_path();

// Sets CYCLONEDDS_URI=file://<repo config> if unset or empty; returns the value
// in effect afterwards (never null). No heap.
const char* ensure_cyclone_config();

// True if CYCLONEDDS_URI was already set by the user when ensure_cyclone_config() ran.
bool cyclone_config_from_user();

}  // namespace calib::dds
