#!/usr/bin/env bash
# Soak (docs/reliability.md): DAYS days of sim time, each 30 imaging passes over
# 15 revolutions (sim/scenarios/soak_day.toml), played by calib-sim at full
# lock-step speed to ONE calib-task process (--serve: it takes one run after
# the other). calib-task's resident memory is sampled from /proc every 50 ms
# and read at the end of each day; the account of each day is calib-sim's
# (exit 0: every tick acknowledged OK) and the task's end-of-run line.
#
#   bash tools/soak.sh [BUILD_DIR] [OUT_DIR] [DAYS]     (defaults: ./build, BUILD_DIR/soak, 3)
#   SOAK_SCENARIO=FILE plays FILE each "day" instead of sim/scenarios/soak_day.toml.
#
# Day 1 is the warm-up (pages of the task's static buffers and Cyclone's pools
# become resident as they are first used). Exit 0 if every day's run ended
# with every tick acknowledged OK and an estimate per imaged pair of markers,
# and the resident memory at the end of every later day is within 64 kB of the
# end of day 1.
set -uo pipefail
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=$(cd "${1:-build}" && pwd)
OUT=${2:-$BUILD/soak}
DAYS=${3:-3}
DOMAIN=44
SCENARIO=${SOAK_SCENARIO:-$REPO/sim/scenarios/soak_day.toml}
rm -rf "$OUT"; mkdir -p "$OUT"
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$REPO/config/cyclonedds.xml}
export CALIB_DDS_TAG=soak-$$

# SOAK_TASK_WRAPPER: a command put before calib-task, e.g. "heaptrack -o DIR/heap"
# (the resident-memory figures are then the wrapper's, not calib-task's).
${SOAK_TASK_WRAPPER:-} "$BUILD/fsw/app/calib-task" --domain $DOMAIN --serve --idle-timeout-s 60 >"$OUT/task.log" 2>&1 &
TASK_PID=$!
trap 'kill -TERM $TASK_PID 2>/dev/null; kill -TERM $SAMPLER 2>/dev/null' EXIT
( echo "wall_s,rss_kb"
  while [ -r "/proc/$TASK_PID/status" ]; do
    echo "$EPOCHREALTIME,$(awk '/^VmRSS:/ {print $2}' "/proc/$TASK_PID/status" 2>/dev/null)"
    sleep 0.05
  done ) >"$OUT/rss.csv" &
SAMPLER=$!

rc_all=0
: >"$OUT/days.csv"
for day in $(seq 1 "$DAYS"); do
  "$BUILD/sim/dds/calib-sim" --domain $DOMAIN --scenario "$SCENARIO" --variant $((day - 1)) \
    --discovery-timeout-s 60 --progress-every 0 >"$OUT/sim$day.log" 2>&1
  rc_sim=$?
  sleep 0.5  # the task's end-of-run work and health
  echo "$day,$rc_sim,$EPOCHREALTIME,$(awk '/^VmRSS:/ {print $2}' "/proc/$TASK_PID/status")" >>"$OUT/days.csv"
  [ "$rc_sim" -ne 0 ] && rc_all=1
done
pkill -TERM -P "$TASK_PID" 2>/dev/null  # calib-task under a wrapper
kill -TERM "$TASK_PID" 2>/dev/null; wait "$TASK_PID" 2>/dev/null
wait "$SAMPLER" 2>/dev/null
trap - EXIT

/usr/bin/python3 - "$OUT" "$rc_all" <<'PY'
import csv, re, sys
out, rc = sys.argv[1], int(sys.argv[2])
ok = rc == 0
rows = [r for r in csv.reader(open(f"{out}/days.csv"))]
ends = re.findall(r"end of run (0x[0-9a-f]+): (\d+) ticks, estimate (\d+), (\d+) marker updates \((\d+) accepted\), "
                  r"(\d+) incomplete ticks", open(f"{out}/task.log").read())
end_rss = []
for d, r in enumerate(rows, 1):
    end_rss.append(int(r[3]) if r[3] else -1)
    e = ends[d - 1] if d <= len(ends) else None
    if e is None:
        print(f"day {d}: calib-sim exit {r[1]}; the task logged no end of run")
        ok = False
        continue
    print(f"day {d}: calib-sim exit {r[1]}; run {e[0]}: {e[1]} ticks, {e[2]} estimates, {e[3]} marker updates "
          f"({e[4]} accepted), {e[5]} incomplete ticks; calib-task resident {r[3]} kB")
    ok = ok and r[1] == "0" and e[5] == "0" and int(e[2]) > 0
growth = max(end_rss[1:], default=end_rss[0]) - end_rss[0]
print(f"resident memory at the end of each day (kB): {end_rss}; after day 1: {growth:+d} kB")
ok = ok and min(end_rss) > 0 and growth < 64
print("soak: OK" if ok else "soak: FAILED")
sys.exit(0 if ok else 1)
PY
