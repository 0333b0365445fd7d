#!/usr/bin/env bash
# Soak (docs/reliability.md): a day of sim time - 30 imaging passes over 15
# revolutions (sim/scenarios/soak_day.toml) - through the three processes at
# full lock-step speed (tools/sil_demo.sh), with calib-task's resident memory
# sampled from /proc every 50 ms. Prints the memory at start, after the first
# fifth and after half of the run (warm-up: pages of the task's static buffers
# and Cyclone's pools become resident as they are first used) and its peak in
# the second half, and the monitor's account of the estimates and counters.
#
#   bash tools/soak.sh [BUILD_DIR] [OUT_DIR]       (defaults: ./build, BUILD_DIR/soak)
#
# Exit 0 if the run ended cleanly, every estimate arrived, and the resident
# memory grew by less than 64 kB over the second half (the task allocates
# nothing after init; Cyclone's allocations per tick are freed again).
set -uo pipefail
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=$(cd "${1:-build}" && pwd)
OUT=${2:-$BUILD/soak}
DOMAIN=44
rm -rf "$OUT"; mkdir -p "$OUT"
export CALIB_DDS_TAG=soak-$$
SIL_OUT=$OUT/run SIL_SCENARIO=$REPO/sim/scenarios/soak_day.toml CALIB_DDS_DOMAIN=$DOMAIN SIL_TIMEOUT_S=600 \
  bash "$REPO/tools/sil_demo.sh" "$BUILD" >"$OUT/sil.log" 2>&1 &
DEMO=$!

# calib-task of this run: the one on our domain (bounded wait for it to start).
TASK_PID=""
for _ in $(seq 1 100); do
  TASK_PID=$(pgrep -f "$BUILD/fsw/app/calib-task --domain $DOMAIN" | head -n 1)
  [ -n "$TASK_PID" ] && break
  sleep 0.05
done
echo "wall_s,rss_kb" >"$OUT/rss.csv"
if [ -n "$TASK_PID" ]; then
  while [ -r "/proc/$TASK_PID/status" ]; do
    rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$TASK_PID/status" 2>/dev/null)
    [ -n "$rss" ] && echo "$EPOCHREALTIME,$rss" >>"$OUT/rss.csv"
    sleep 0.05
  done
fi
wait "$DEMO"; RC=$?

/usr/bin/python3 - "$OUT" "$RC" <<'PY'
import csv, json, sys
out, rc = sys.argv[1], int(sys.argv[2])
rows = [(float(r["wall_s"]), int(r["rss_kb"])) for r in csv.DictReader(open(f"{out}/rss.csv"))]
rows = [(t - rows[0][0], kb) for t, kb in rows]
s = json.load(open(f"{out}/run/summary.json"))
h = s["health"]
ok = rc == 0 and len(rows) >= 10
print(f"soak: scenario {s['scenario']}, {h['ticks']} ticks, exit {rc}")
if rows:
    fifth, half = rows[len(rows) // 5][1], rows[len(rows) // 2][1]
    peak = max(r[1] for r in rows[len(rows) // 2:])
    print(f"calib-task resident memory: {rows[0][1]} kB at start, {fifth} kB after a fifth of the run, {half} kB "
          f"after half, peak in the second half {peak} kB (+{peak - half} kB); {len(rows)} samples over "
          f"{rows[-1][0]:.1f} s")
    ok = ok and peak - half < 64
print(f"estimates: {s['estimates_received']} received, {s['estimates_missing']} missing; final #{s['final']['seq']}, "
      f"{s['final']['markers_processed']} marker updates ({s['final']['accepted']} accepted)")
print(f"inputs: star tracker {h['star_tracker']['received']} received / {h['star_tracker']['rejected']} rejected, "
      f"GPS {h['gps']['received']} / {h['gps']['rejected']}, centroids {h['centroid']['received']} / "
      f"{h['centroid']['rejected']} {h['centroid'].get('rejected_by_reason', {})}")
print(f"error rot_log(C_true C^T) arcsec: {[round(e, 2) for e in s['error_arcsec']]}, "
      f"sigma {[round(x, 2) for x in s['final']['sigma_arcsec']]}")
ok = ok and s["estimates_missing"] == 0 and not s.get("ambiguous", False)
print("soak: OK" if ok else "soak: FAILED")
sys.exit(0 if ok else 1)
PY
