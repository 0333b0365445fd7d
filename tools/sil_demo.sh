#!/usr/bin/env bash
# The software-in-the-loop demo (docs/dds.md): calib-task (the flight process),
# calib-ground monitor and calib-sim playing the paper's Table 3 scenario,
# variant 0, over loopback DDS. Builds nothing; all three end by themselves
# (bounded), then the monitor's result is printed.
#
#   bash tools/sil_demo.sh [--out DIR] [BUILD_DIR]   (defaults: BUILD_DIR/sil_demo, ./build)
#
# --out DIR: the monitor's output directory (its --out) and the three logs.
# Environment: CYCLONEDDS_URI (default: the repository's loopback config),
# CALIB_DDS_DOMAIN (default 42), CALIB_DDS_TAG (default: unique per run),
# SIL_OUT (the same as --out), SIL_TIMEOUT_S (default 300),
# SIL_SCENARIO (default: sim/scenarios/table3.toml),
# SIL_SIM_ARGS (more calib-sim options, split on spaces, e.g. the onboard tuning
# of a moving theta: "--onboard-harmonic 2 --onboard-rw 0.2 --onboard-harmonic-rate 10"),
# SIL_REALTIME_FACTOR (pace the sim at F x real time; default: as fast as lock-step),
# SIL_SECURITY=1 (DDS Security, docs/security.md: makes a throw-away test PKI in
# BUILD_DIR/sil_demo_pki with tools/security/make_test_pki.sh and runs all three
# processes secure, each with its role; still loopback only).
set -uo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
case "${1:-}" in
  --out) SIL_OUT=${2:?"sil_demo: --out needs a directory"}; shift 2 ;;
  --out=*) SIL_OUT=${1#--out=}; shift ;;
esac
BUILD_ARG=${1:-build}
if [ ! -d "$BUILD_ARG" ]; then
  echo "sil_demo: build directory '$BUILD_ARG' not found (build first: cmake -S . -B build && cmake --build build -j2)" >&2
  exit 2
fi
BUILD=$(cd "$BUILD_ARG" && pwd)
TASK=$BUILD/fsw/app/calib-task
SIM=$BUILD/sim/dds/calib-sim
GROUND=$BUILD/ground/calib-ground
for exe in "$TASK" "$SIM" "$GROUND"; do
  if [ ! -x "$exe" ]; then
    echo "sil_demo: $exe missing (build first: cmake --build $BUILD_ARG -j2)" >&2
    exit 2
  fi
done

# Loopback only: the repository's Cyclone config unless the user set one.
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$REPO/config/cyclonedds.xml}
# A discovery tag of our own: a concurrent demo or test run cannot interfere.
export CALIB_DDS_TAG=${CALIB_DDS_TAG:-sil-demo-$$}
DOMAIN=${CALIB_DDS_DOMAIN:-42}
OUT=${SIL_OUT:-$BUILD/sil_demo}
TIMEOUT_S=${SIL_TIMEOUT_S:-300}
SCENARIO=${SIL_SCENARIO:-$REPO/sim/scenarios/table3.toml}
mkdir -p "$OUT"

# One switch for the three processes: each takes --security DIR (its role is its own).
SEC=()
if [ "${SIL_SECURITY:-0}" = 1 ]; then
  PKI=$BUILD/sil_demo_pki
  bash "$REPO/tools/security/make_test_pki.sh" "$PKI" >/dev/null || { echo "sil_demo: cannot make the test PKI" >&2; exit 1; }
  SEC=(--security "$PKI")
  echo "SIL demo: DDS Security on (test PKI $PKI)"
fi

echo "SIL demo: scenario $(basename "$SCENARIO"), variant 0, domain $DOMAIN, CYCLONEDDS_URI=$CYCLONEDDS_URI"
echo "          logs and plots in $OUT"

PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  sleep 0.5
  for p in "${PIDS[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
}
trap cleanup EXIT INT TERM

"$TASK" --domain "$DOMAIN" "${SEC[@]}" --idle-timeout-s 60 >"$OUT/task.log" 2>&1 &
TASK_PID=$!; PIDS+=("$TASK_PID")
"$GROUND" monitor --domain "$DOMAIN" "${SEC[@]}" --out "$OUT" --timeout 60 >"$OUT/monitor.log" 2>&1 &
MON_PID=$!; PIDS+=("$MON_PID")
# The sim waits (bounded) until the task is ready and the monitor is matched.
"$SIM" --domain "$DOMAIN" "${SEC[@]}" --scenario "$SCENARIO" --variant 0 --wait-monitors 1 --discovery-timeout-s 60 \
  ${SIL_REALTIME_FACTOR:+--realtime-factor "$SIL_REALTIME_FACTOR"} ${SIL_SIM_ARGS:-} >"$OUT/sim.log" 2>&1 &
SIM_PID=$!; PIDS+=("$SIM_PID")

deadline=$((SECONDS + TIMEOUT_S))
while kill -0 "$TASK_PID" 2>/dev/null || kill -0 "$MON_PID" 2>/dev/null || kill -0 "$SIM_PID" 2>/dev/null; do
  if [ "$SECONDS" -ge "$deadline" ]; then
    echo "sil_demo: processes still running after ${TIMEOUT_S} s; stopping them" >&2
    break
  fi
  sleep 0.2
done
cleanup
wait "$SIM_PID"; RC_SIM=$?
wait "$TASK_PID"; RC_TASK=$?
wait "$MON_PID"; RC_MON=$?
trap - EXIT INT TERM

echo
echo "--- calib-sim ($RC_SIM)"; cat "$OUT/sim.log"
echo "--- calib-task ($RC_TASK)"; cat "$OUT/task.log"
echo "--- calib-ground monitor ($RC_MON)"; cat "$OUT/monitor.log"

if [ "$RC_SIM" -ne 0 ] || [ "$RC_TASK" -ne 0 ] || [ "$RC_MON" -ne 0 ]; then
  echo "sil_demo: FAILED (exit codes: sim $RC_SIM, task $RC_TASK, monitor $RC_MON)" >&2
  exit 1
fi
echo
echo "sil_demo: OK - convergence plot: $OUT/convergence.png"
if [ -f "$OUT/track.png" ]; then echo "sil_demo: theta moves - the live track against the truth: $OUT/track.png"; fi
