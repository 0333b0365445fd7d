#!/usr/bin/env bash
# Every calib-* DDS program refuses to start when the Cyclone config that
# CYCLONEDDS_URI names is missing, empty or not a regular file: exit code 1 and
# the file named on stderr, before any DDS entity exists (Cyclone itself would
# take the last two silently, with its defaults: every interface).
#   refuse_config.sh CALIB_TASK CALIB_SIM CALIB_GROUND
set -uo pipefail
TASK=$1 SIM=$2 GROUND=$3
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
: >"$WORK/empty.xml"
mkdir "$WORK/a_directory"
export CALIB_DDS_TAG=refuse-config-$$
fail=0
for cfg in "$WORK/missing.xml" "$WORK/empty.xml" "$WORK/a_directory"; do
  for prog in task sim monitor; do
    case $prog in
      task) cmd=("$TASK" --domain 7 --idle-timeout-s 1 --quiet) ;;
      sim) cmd=("$SIM" --domain 7 --discovery-timeout-s 1) ;;
      monitor) cmd=("$GROUND" monitor --domain 7 --timeout 1 --out "$WORK/mon") ;;
    esac
    CYCLONEDDS_URI="file://$cfg" timeout 20 "${cmd[@]}" >"$WORK/out" 2>"$WORK/err"
    rc=$?
    if [ "$rc" -ne 1 ] || ! grep -qF "DDS config '$cfg'" "$WORK/err"; then
      echo "FAIL: $prog with $cfg: exit $rc (want 1), stderr:"; cat "$WORK/err"
      fail=1
    else
      echo "ok: $prog refuses $(basename "$cfg"): $(head -n 1 "$WORK/err")"
    fi
  done
done
exit $fail
