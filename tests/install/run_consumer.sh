#!/usr/bin/env bash
# Installs the build tree into a scratch prefix, then builds and runs a consumer
# project against it twice: with find_package(calib) and with pkg-config.
# With `man` (the build made the man pages), also checks the installed pages.
#   run_consumer.sh BUILD_DIR SOURCE_DIR SCRATCH_DIR [man|no-man]
set -euo pipefail
BUILD=$1; SRC=$2; SCRATCH=$3; MAN=${4:-no-man}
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
if [ "$MAN" = man ]; then
  # A page per program and per calib-ground subcommand, made from its --help: its
  # options and exit codes, the installed data directories, no build or source path.
  for p in calib-task calib-sim calib-ground calib-ground-paper calib-ground-montecarlo calib-ground-convergence calib-ground-faults \
           calib-ground-export calib-ground-solve calib-ground-campaign \
           calib-ground-monitor calib-ground-record; do
    page=$PREFIX/share/man/man1/$p.1
    [ -s "$page" ] || { echo "install: man page $p.1 missing"; exit 1; }
    upper=$(echo "$p" | tr a-z A-Z)
    grep -q "^\.TH $upper \"1\"" "$page" || { echo "install: $p.1 has no .TH $upper header"; head -n 3 "$page"; exit 1; }
    text=$(sed -e 's/\\-/-/g' "$page")
    grep -qE -- "--[a-z]+" <<<"$text" || { echo "install: $p.1 lists no options"; exit 1; }
    grep -qi "exit" <<<"$text" || { echo "install: $p.1 says nothing of exit codes"; exit 1; }
    if grep -qF -- "$SRC" <<<"$text" || grep -qF -- "$BUILD" <<<"$text"; then
      echo "install: $p.1 names the source or build tree"; exit 1
    fi
  done
  sed -e 's/\\-/-/g' "$PREFIX/share/man/man1/calib-sim.1" | grep -c "share/calib/scenarios/table3.toml" >/dev/null \
    || { echo "install: calib-sim.1 does not show the installed scenario as the default"; exit 1; }
  sed -e 's/\\-/-/g' "$PREFIX/share/man/man1/calib-ground-paper.1" | grep -c -- "--table" >/dev/null \
    || { echo "install: calib-ground-paper.1 does not list --table"; exit 1; }
  if command -v man >/dev/null; then
    rendered=$(MANWIDTH=100 man -l "$PREFIX/share/man/man1/calib-ground-monitor.1" 2>&1)
    grep -q "Exit status" <<<"$rendered" || { echo "install: man cannot render calib-ground-monitor.1"; exit 1; }
  fi
  echo "man pages: OK"
fi
echo "consumer: OK"
