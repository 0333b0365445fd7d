#!/usr/bin/env bash
# Installs the build tree into a scratch prefix, then builds and runs a consumer
# project against it twice: with find_package(calib) and with pkg-config.
#   run_consumer.sh BUILD_DIR SOURCE_DIR SCRATCH_DIR
set -euo pipefail
BUILD=$1; SRC=$2; SCRATCH=$3
rm -rf "$SCRATCH"; mkdir -p "$SCRATCH"
PREFIX=$SCRATCH/prefix
cmake --install "$BUILD" --prefix "$PREFIX" >"$SCRATCH/install.log"
for f in bin/calib-task bin/calib-sim bin/calib-ground share/calib/config/cyclonedds.xml \
         share/calib/scenarios/table3.toml include/calib/core/onboard_calibrator.hpp \
         lib/cmake/calib/calibConfig.cmake lib/pkgconfig/calib.pc share/doc/calib/LICENSE; do
  [ -e "$PREFIX/$f" ] || { echo "install: $f missing"; exit 1; }
done
cmake -S "$SRC/tests/install/consumer" -B "$SCRATCH/consumer" -DCMAKE_PREFIX_PATH="$PREFIX" >"$SCRATCH/configure.log"
cmake --build "$SCRATCH/consumer" >"$SCRATCH/build.log"
"$SCRATCH/consumer/one_update"
PKG_CONFIG_PATH=$PREFIX/lib/pkgconfig
export PKG_CONFIG_PATH
# shellcheck disable=SC2046
c++ -std=c++20 -o "$SCRATCH/one_update_pc" "$SRC/tests/install/consumer/main.cpp" $(pkg-config --cflags --libs calib)
"$SCRATCH/one_update_pc"
# The installed programs find their data in the prefix, not in this source tree.
for p in calib-ground calib-sim calib-task; do "$PREFIX/bin/$p" --version; done
"$PREFIX/bin/calib-sim" --help | grep -q "$PREFIX/share/calib/scenarios/table3.toml" || { echo "calib-sim does not default to the installed scenarios"; exit 1; }
echo "consumer: OK"
