#pragma once
// What a binary is and where its data lives: the release version, the git
// state it was built from, and the installed data directory. Flight-safe (no
// heap, no exceptions); every program prints it under --version and every
// report carries it.
namespace calib {

const char* version();       // project(VERSION), e.g. "0.2.0"
const char* git_describe();  // `git describe --tags --always --dirty` at build time, or "unknown"
const char* git_hash();      // full commit hash at build time, or "unknown"

// Where the project's data lives, found relative to the running program: in an
// install tree, PREFIX/share/calib/{config,scenarios} beside PREFIX/bin (the
// install is recognised by its config/cyclonedds.xml); otherwise the source
// tree the binary was built from ({SOURCE}/config, {SOURCE}/sim/scenarios), so
// a build directory works without installing. Never null, no trailing slash.
const char* config_dir();
const char* scenario_dir();

}  // namespace calib
