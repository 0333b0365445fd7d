#!/usr/bin/env bash
# One three-day soak run (tools/soak.sh, sim/scenarios/soak_3days.toml) with
# calib-task's heap account printed into its log (glibc's malloc_stats(),
# called through gdb) 2 s and 4 s after the play starts; the end-of-run line
# gives the last one. docs/reliability.md "Soak: the reserved heap". gdb stops
# the task for a moment and its call touches pages of its own, so the soak's
# resident-memory check of this run is not meaningful (it fails).
#
#   bash tools/malloc_trace/heap_within_run.sh OUT_PREFIX   (run from the repository, build in ./build)
set -uo pipefail
OUT=$1
( SOAK_SCENARIO=sim/scenarios/soak_3days.toml bash tools/soak.sh build "$OUT" 1 >"$OUT.out" 2>&1 ) &
RUN=$!
PID=""
for _ in $(seq 1 200); do PID=$(pgrep -n -f "calib-task --domain 44 --serve"); [ -n "$PID" ] && break; sleep 0.05; done
for _ in $(seq 1 400); do grep -q "playing" "$OUT/sim1.log" 2>/dev/null && break; sleep 0.05; done
for _ in 1 2; do
  sleep 2
  gdb -p "$PID" -batch -ex 'call (void)malloc_stats()' >/dev/null 2>&1
done
wait $RUN
echo "play: $(grep -oE 'ticks in [0-9.]+ s' "$OUT/sim1.log"); heap in use at 2 s and 4 s (bytes):" \
  "$(grep -A2 '^Total' "$OUT/task.log" | awk '/in use/ {print $5}' | paste -sd' '); at the end:" \
  "$(grep -oE 'heap 0x[0-9a-f]+: [0-9]+ kB in use' "$OUT/task.log")"
