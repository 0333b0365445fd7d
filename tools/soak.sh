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
#   SOAK_TASK_ARGS: more calib-task options, e.g. "--heap-reserve-mb 0" (glibc's
#   defaults instead of the reserved heap: the memory then creeps and the
#   checks fail).
#
# calib-task's resident memory (VmRSS) and minor page faults are sampled from
# /proc every 50 ms. Its heap is reserved at start (--heap-reserve-mb, default
# 8 MB: docs/reliability.md "Soak: the reserved heap"), so neither may move:
# - within a run: the first third of the play (calib-sim's wall time from
#   "playing" to "done", its log lines time-stamped) is the warm-up: the task's
#   static buffers and Cyclone's pools become resident as first used; after it
#   the resident memory does not grow (0 kB) and no page is faulted in;
# - across runs: the resident memory at the end of every later run equals that
#   at the end of run 1 (a new sim process each run), and the heap in use (the
#   task's end-of-run line) stays inside the reservation. The heap in use does
#   grow from run to run (Cyclone keeps state per remote participant that came
#   and went, 6-38 kB a sim process): printed, and the reservation's
#   headroom with it.
# OUT/rss.png plots the resident memory and the page faults over the soak (gnuplot).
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

# SOAK_TASK_WRAPPER: a command put before calib-task, e.g. "heaptrack -o DIR/heap"
# (the resident-memory figures are then the wrapper's, not calib-task's).
# shellcheck disable=SC2086  # the wrapper and the options are words
${SOAK_TASK_WRAPPER:-} "$BUILD/fsw/app/calib-task" --domain $DOMAIN --serve --idle-timeout-s 60 ${SOAK_TASK_ARGS:-} \
  >"$OUT/task.log" 2>&1 &
TASK_PID=$!
trap 'kill -TERM $TASK_PID 2>/dev/null; kill -TERM $SAMPLER 2>/dev/null' EXIT
# Field 10 of /proc/PID/stat: the minor page faults so far (a new page touched).
( echo "wall_s,rss_kb,minor_faults"
  while [ -r "/proc/$TASK_PID/status" ]; do
    echo "$EPOCHREALTIME,$(awk '/^VmRSS:/ {print $2}' "/proc/$TASK_PID/status" 2>/dev/null),$(cut -d' ' -f10 "/proc/$TASK_PID/stat" 2>/dev/null)"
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

# The resident memory and page faults over the soak, one line per run's end:
# OUT/rss.png (a look instead of the CSV; skipped without gnuplot).
if command -v gnuplot >/dev/null; then
  gnuplot 2>"$OUT/plot.log" <<GP || echo "soak: the plot failed (see $OUT/plot.log)"
set terminal pngcairo size 1000,700 font 'Sans,10' noenhanced
set output '$OUT/rss.png'
set datafile separator ','
set multiplot layout 2,1 title 'calib-task over the soak ($DAYS run(s) of $(basename "$SCENARIO"))'
t0 = $(awk -F, 'NR == 2 { print $1; exit }' "$OUT/rss.csv")
set xlabel 'wall time since calib-task started (s)'
set ylabel 'resident memory (kB)'
set grid
plot '$OUT/rss.csv' every ::1 using (\$1 - t0):2 with steps title 'VmRSS', \
     '$OUT/days.csv' using (\$3 - t0):4 with points pt 7 title 'end of a run'
set ylabel 'minor page faults since start'
plot '$OUT/rss.csv' every ::1 using (\$1 - t0):3 with steps title 'page faults'
unset multiplot
GP
fi

/usr/bin/python3 - "$OUT" "$rc_all" <<'PY'
import csv, re, sys
out, rc = sys.argv[1], int(sys.argv[2])
ok = rc == 0
rows = [r for r in csv.reader(open(f"{out}/days.csv"))]
ends = re.findall(r"end of run (0x[0-9a-f]+): (\d+) ticks, estimate (\d+), (\d+) marker updates \((\d+) accepted\), "
                  r"(\d+) incomplete ticks", open(f"{out}/task.log").read())
heaps = re.findall(r"heap (0x[0-9a-f]+): (\d+) kB in use of (\d+) kB, (\d+) kB mapped apart",
                   open(f"{out}/task.log").read())
samples = [(float(t), int(k), int(f)) for t, k, f in list(csv.reader(open(f"{out}/rss.csv")))[1:] if k and f]
end_rss = []
within = []
faults = []
for d, r in enumerate(rows, 1):
    # The play, from calib-sim's time-stamped log: its first third is the warm-up.
    sim_log = open(f"{out}/sim{d}.log").read()
    play = re.search(r"^(\S+) calib-sim: calib-task ready; playing", sim_log, re.M)
    done = re.search(r"calib-sim: done: \d+ ticks in ([0-9.]+) s wall", sim_log)
    run = []
    if play and done:
        warm, end = float(play.group(1)) + float(done.group(1)) / 3.0, float(play.group(1)) + float(done.group(1))
        run = [(k, f) for t, k, f in samples if warm <= t <= end]
    within.append(max(k for k, _ in run) - run[0][0] if run else None)
    faults.append(run[-1][1] - run[0][1] if run else None)
    end_rss.append(int(r[3]) if r[3] else -1)
    e = ends[d - 1] if d <= len(ends) else None
    if e is None:
        print(f"day {d}: calib-sim exit {r[1]}; the task logged no end of run")
        ok = False
        continue
    print(f"day {d}: calib-sim exit {r[1]}, monitor exit {r[4]}; run {e[0]}: {e[1]} ticks, {e[2]} estimates, "
          f"{e[3]} marker updates ({e[4]} accepted), {e[5]} incomplete ticks; calib-task resident {r[3]} kB "
          f"at the end, {within[-1] if within[-1] is not None else 'no sample'} kB growth and "
          f"{faults[-1] if faults[-1] is not None else 'no sample'} page faults after the run's warm-up "
          f"({len(run)} samples)")
    if d <= len(heaps):
        h = heaps[d - 1]
        print(f"day {d}: heap {h[1]} kB in use of {h[2]} kB at the end, {h[3]} kB mapped apart")
    ok = ok and r[1] == "0" and r[4] == "0" and e[5] == "0" and int(e[2]) > 0
growth = max(end_rss[1:], default=end_rss[0]) - end_rss[0]
print(f"within runs: largest growth after the warm-up {max((w for w in within if w is not None), default=-1)} kB, "
      f"page faults {max((f for f in faults if f is not None), default=-1)}")
in_use = [int(h[1]) for h in heaps]
if heaps:
    print(f"across runs: heap in use at the end of each run (kB): {in_use}; after run 1: "
          f"{in_use[-1] - in_use[0]:+d} kB; the reservation's headroom at the end: {int(heaps[-1][2]) - in_use[-1]} kB")
# The heap stays inside the reservation: nothing mapped apart, in use below what was reserved.
inside = len(heaps) == len(rows) and all(int(h[3]) == 0 and int(h[1]) < int(h[2]) for h in heaps)
print(f"across runs: resident memory at the end of each run (kB): {end_rss}; after run 1: {growth:+d} kB")
failed = [what for what, bad in [
    ("a run did not end cleanly", not ok),
    ("no resident memory read", min(end_rss) <= 0),
    ("resident memory grew across runs", growth > 0),
    ("heap outside the reservation", not inside),
    ("resident memory grew after a warm-up", any(w != 0 for w in within)),
    ("page faults after a warm-up", any(f != 0 for f in faults))] if bad]
print("soak: OK" if not failed else "soak: FAILED: " + "; ".join(failed))
ok = not failed
sys.exit(0 if ok else 1)
PY
