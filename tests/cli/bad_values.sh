#!/usr/bin/env bash
# Every time, size and id option of the three programs refuses NaN, infinities,
# negative ids and seeds and out-of-range values with exit code 2 and the
# option named, before anything runs (CLI11's Range alone lets NaN through,
# and "-1" into an unsigned option wraps to 2^64 - 1).
#   bad_values.sh CALIB_TASK CALIB_SIM CALIB_GROUND
set -uo pipefail
TASK=$1 SIM=$2 GROUND=$3
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
fail=0
# expect_refused WHAT_STDERR_NAMES COMMAND...
expect_refused() {
  local names=$1; shift
  timeout 20 "$@" >"$OUT/out" 2>"$OUT/err"
  local rc=$?
  if [ "$rc" -ne 2 ] || ! grep -qF -- "$names" "$OUT/err"; then
    echo "FAIL: $* -> exit $rc (want 2, stderr naming '$names'):"; head -n 3 "$OUT/err"; fail=1
  else
    echo "ok: refused: ${*:2}"
  fi
}
for v in nan inf -inf 1e400; do
  expect_refused --discovery-timeout-s "$SIM" --discovery-timeout-s "$v"
  expect_refused --ack-timeout-s "$SIM" --ack-timeout-s "$v"
  expect_refused --linger-s "$SIM" --linger-s "$v"
  expect_refused --realtime-factor "$SIM" --realtime-factor "$v"
  for o in --onboard-rw --onboard-harmonic --onboard-harmonic-rate; do
    expect_refused "$o" "$SIM" "$o" "$v"
  done
  expect_refused --timeout "$GROUND" monitor --timeout "$v"
  expect_refused --timeout "$GROUND" record --out "$OUT/rec" --timeout "$v"
  for o in --idle-timeout-s --stall-s --sample-wait-s --health-period-s --linger-s; do
    expect_refused "$o" "$TASK" "$o" "$v"
  done
done
expect_refused --idle-timeout-s=nan "$TASK" --idle-timeout-s=nan
expect_refused --serve=1 "$TASK" --serve=1
expect_refused --seed "$SIM" --seed=-1
expect_refused --seed "$SIM" --seed -1
expect_refused --variant "$SIM" --variant -1
expect_refused --progress-every "$SIM" --progress-every -5
expect_refused --seed "$GROUND" convergence --seed -1
expect_refused --variant "$GROUND" convergence --variant -1
expect_refused --seed "$GROUND" paper --table 3 --seed -1
expect_refused --seed "$GROUND" montecarlo --scenario /dev/null --seed -1
expect_refused --runs "$GROUND" paper --table 3 --runs 1
expect_refused --runs "$GROUND" paper --table 3 --runs 0
expect_refused --domain "$TASK" --domain -1
for v in nan -1 1025 1.5; do
  expect_refused --heap-reserve-mb "$TASK" --heap-reserve-mb "$v"
done
expect_refused --domain "$SIM" --domain 231
expect_refused --domain "$GROUND" monitor --domain 231
expect_refused --domain "$GROUND" record --out "$OUT/rec" --domain 231
expect_refused --out "$GROUND" record --domain 7
expect_refused --wait-recorders "$SIM" --wait-recorders -1
for o in --onboard-rw --onboard-harmonic --onboard-harmonic-rate; do
  expect_refused "$o" "$SIM" "$o" -1
  expect_refused "$o" "$SIM" "$o" 1000
done
# One value for every axis or three: two are refused, and each of three is checked.
expect_refused --onboard-rw "$SIM" --onboard-rw 0.5 0.25
expect_refused --onboard-rw "$SIM" --onboard-rw 0.5 0.25 nan
# A data set is played as it is: no onboard tuning of the sim's.
expect_refused --onboard "$SIM" --replay "$(dirname "$0")/../../data/example" --onboard-harmonic 5
# The same options as --name=value are taken: idle timeout, exit 3.
timeout 20 "$TASK" --domain=7 --idle-timeout-s=0.3 --quiet >"$OUT/out" 2>"$OUT/err"
rc=$?
if [ "$rc" -ne 3 ]; then echo "FAIL: calib-task --domain=7 --idle-timeout-s=0.3: exit $rc (want 3)"; cat "$OUT/err"; fail=1
else echo "ok: --name=value taken"; fi
# A scenario calib-task cannot play is a set-up error (exit 1), named: no catalogue.
timeout 60 "$SIM" --scenario "$(dirname "$0")/../../sim/scenarios/table1.toml" --discovery-timeout-s 1 >"$OUT/out" 2>"$OUT/err"
rc=$?
if [ "$rc" -ne 1 ] || ! grep -qF "no known marker" "$OUT/err"; then
  echo "FAIL: calib-sim on a scenario without a catalogue: exit $rc (want 1, 'no known marker'):"; cat "$OUT/err"; fail=1
else
  echo "ok: refused: a SIL scenario without a catalogue"
fi
exit $fail
