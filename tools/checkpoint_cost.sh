#!/usr/bin/env bash
# What warm restart costs per tick: the Table 3 SIL run (calib-sim and
# calib-task over loopback DDS, domain 199) RUNS times without and RUNS times
# with `calib-task --checkpoint`, printing calib-sim's per-tick wall time.
#   tools/checkpoint_cost.sh [BUILD_DIR] [RUNS]      (docs/reliability.md)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build}" && pwd)
RUNS=${2:-3}
export CYCLONEDDS_URI="file://$ROOT/config/cyclonedds.xml"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
for mode in plain checkpoint; do
  for i in $(seq "$RUNS"); do
    export CALIB_DDS_TAG="checkpoint-cost-$$-$mode-$i"
    extra=()
    [ "$mode" = checkpoint ] && extra=(--checkpoint "$WORK/task.checkpoint")
    rm -f "$WORK/task.checkpoint"
    "$BUILD/fsw/app/calib-task" --domain 199 --quiet --idle-timeout-s 60 "${extra[@]}" &
    task=$!
    "$BUILD/sim/dds/calib-sim" --domain 199 --progress-every 0 | grep -o "done: .* per tick" | sed "s/^/$mode: /"
    wait "$task"
  done
done
