#!/usr/bin/env bash
# Soak (docs/reliability.md): DAYS runs, each a day of sim time by default (30
# imaging passes over 15 revolutions, sim/scenarios/soak_day.toml), played by
# calib-sim at full lock-step speed to ONE calib-task process (--serve: it
# takes one run after the other), with a calib-ground monitor per run: the
# three processes of the rig. calib-task's resident memory is sampled from
# /proc every 50 ms; the account of each run is calib-sim's (exit 0: every
# tick acknowledged OK), the task's end-of-run line and the monitor's exit.
#
#   bash tools/soak.sh [BUILD_DIR] [OUT_DIR] [DAYS]     (defaults: ./build, BUILD_DIR/soak, 3)
#   SOAK_SCENARIO=FILE plays FILE in each run instead of sim/scenarios/soak_day.toml;
#   sim/scenarios/soak_3days.toml is three days in one run.
#   SOAK_MONITOR=0 runs without the monitor (sim and task only).
#
# Two memory checks:
# - within a run: the first third of the play (calib-sim's wall time from
#   "playing" to "done", its log lines time-stamped) is the warm-up: the task's
#   static buffers and Cyclone's pools become resident as first used; the
#   resident memory after it stays within 32 kB (8 pages) of its value at that
#   point. Before the fix of docs/reliability.md ("Soak") it grew by 20-88 kB
#   in a three-day run on an idle machine (7 of 8 runs over 32 kB); after it,
#   0-24 kB in 20 of 24 runs at a load of 5.5-10 (32, 44, 104 and 112 kB in
#   the other four: Cyclone's freelists' high-water mark when its threads
#   lag, and one fast run not explained);
# - across runs: the resident memory at the end of every later run is within
#   64 kB of the end of run 1 (a new sim process each run; Cyclone keeps state
#   per remote participant that came and went: not met, docs/reliability.md).
# Exit 0 if every run ended with every tick acknowledged OK, an estimate per
# imaged pair of markers and the monitor's end of run, and both checks hold.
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

# calib-task runs with the glibc malloc tunables of config/calib-task.tunables
# (the per-thread cache off: docs/reliability.md, "Soak"), as in
# tools/sil_demo.sh; CALIB_TASK_TUNABLES overrides them (empty: glibc's defaults).
TUNABLES=${CALIB_TASK_TUNABLES-$(grep -v '^#' "$REPO/config/calib-task.tunables" | tr -s '[:space:]' ':' | sed 's/^://; s/:$//')}
# SOAK_TASK_WRAPPER: a command put before calib-task, e.g. "heaptrack -o DIR/heap"
# (the resident-memory figures are then the wrapper's, not calib-task's).
env ${TUNABLES:+GLIBC_TUNABLES=$TUNABLES} ${SOAK_TASK_WRAPPER:-} "$BUILD/fsw/app/calib-task" --domain $DOMAIN --serve \
  --idle-timeout-s 60 >"$OUT/task.log" 2>&1 &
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
  rc_monitor=0
  if [ "${SOAK_MONITOR:-1}" = 1 ]; then
    "$BUILD/ground/calib-ground" monitor --domain $DOMAIN --out "$OUT/monitor$day" --timeout 60 --quiet --no-plot \
      --next-run >"$OUT/monitor$day.log" 2>&1 &
    MONITOR_PID=$!
  fi
  "$BUILD/sim/dds/calib-sim" --domain $DOMAIN --scenario "$SCENARIO" --variant $((day - 1)) \
    --wait-monitors "${SOAK_MONITOR:-1}" --discovery-timeout-s 60 --progress-every 0 2>&1 |
    while IFS= read -r line; do printf '%s %s\n' "$EPOCHREALTIME" "$line"; done >"$OUT/sim$day.log"
  rc_sim=${PIPESTATUS[0]}
  if [ "${SOAK_MONITOR:-1}" = 1 ]; then
    wait "$MONITOR_PID"
    rc_monitor=$?
  fi
  sleep 0.5  # the task's end-of-run work and health
  echo "$day,$rc_sim,$EPOCHREALTIME,$(awk '/^VmRSS:/ {print $2}' "/proc/$TASK_PID/status"),$rc_monitor" \
    >>"$OUT/days.csv"
  [ "$rc_sim" -ne 0 ] || [ "$rc_monitor" -ne 0 ] && rc_all=1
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
samples = [(float(t), int(k)) for t, k in list(csv.reader(open(f"{out}/rss.csv")))[1:] if k]
end_rss = []
within = []
for d, r in enumerate(rows, 1):
    # The play, from calib-sim's time-stamped log: its first third is the warm-up.
    sim_log = open(f"{out}/sim{d}.log").read()
    play = re.search(r"^(\S+) calib-sim: calib-task ready; playing", sim_log, re.M)
    done = re.search(r"calib-sim: done: \d+ ticks in ([0-9.]+) s wall", sim_log)
    run = []
    if play and done:
        warm, end = float(play.group(1)) + float(done.group(1)) / 3.0, float(play.group(1)) + float(done.group(1))
        run = [k for t, k in samples if warm <= t <= end]
    within.append(max(run) - run[0] if run else None)
    end_rss.append(int(r[3]) if r[3] else -1)
    e = ends[d - 1] if d <= len(ends) else None
    if e is None:
        print(f"day {d}: calib-sim exit {r[1]}; the task logged no end of run")
        ok = False
        continue
    print(f"day {d}: calib-sim exit {r[1]}, monitor exit {r[4]}; run {e[0]}: {e[1]} ticks, {e[2]} estimates, "
          f"{e[3]} marker updates ({e[4]} accepted), {e[5]} incomplete ticks; calib-task resident {r[3]} kB "
          f"at the end, {within[-1] if within[-1] is not None else 'no sample'} kB growth after the run's warm-up "
          f"({len(run)} samples)")
    ok = ok and r[1] == "0" and r[4] == "0" and e[5] == "0" and int(e[2]) > 0
growth = max(end_rss[1:], default=end_rss[0]) - end_rss[0]
print(f"within runs: largest growth after the warm-up {max((w for w in within if w is not None), default=-1)} kB")
print(f"across runs: resident memory at the end of each run (kB): {end_rss}; after run 1: {growth:+d} kB")
ok = ok and min(end_rss) > 0 and growth < 64 and all(w is not None and w < 32 for w in within)
print("soak: OK" if ok else "soak: FAILED")
sys.exit(0 if ok else 1)
PY
