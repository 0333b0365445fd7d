#!/usr/bin/env bash
# One three-day soak run (tools/soak.sh, sim/scenarios/soak_3days.toml) with
# calib-task's /proc/PID/smaps copied 2 s into the play and at its end, and
# the difference of their resident sizes per mapping printed (which mapping
# grew: the main [heap], a thread's malloc arena - a 64 MB-aligned anonymous
# mapping -, a stack, a library). With MTRACE=1 calib-task also runs under
# malloc_trace.so (built here into OUT) and its thread names are saved, for
# tools/malloc_trace/analyse.py OUT ...  docs/reliability.md, "Soak".
#
#   bash tools/malloc_trace/trace_soak.sh [BUILD_DIR] [OUT_DIR]   (defaults: ./build, BUILD_DIR/trace_soak)
#   SOAK_TASK_ARGS as for tools/soak.sh ("--heap-reserve-mb 0": glibc's defaults).
set -uo pipefail
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BUILD=$(cd "${1:-build}" && pwd)
OUT=${2:-$BUILD/trace_soak}
rm -rf "$OUT"; mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
WRAP=""
if [ "${MTRACE:-0}" = 1 ]; then
  gcc -O2 -shared -fPIC -o "$OUT/malloc_trace.so" "$REPO/tools/malloc_trace/malloc_trace.c" || exit 1
  WRAP="env LD_PRELOAD=$OUT/malloc_trace.so MTRACE_OUT=$OUT/mt"
fi
( cd "$REPO" && SOAK_SCENARIO=sim/scenarios/soak_3days.toml SOAK_TASK_WRAPPER="$WRAP" \
    bash tools/soak.sh "$BUILD" "$OUT/soak" 1 >"$OUT/soak.out" 2>&1 ) &
RUN=$!
PID=""
for _ in $(seq 1 200); do
  PID=$(pgrep -n -f "calib-task --domain 44 --serve" || true)
  [ -n "$PID" ] && break
  sleep 0.05
done
for _ in $(seq 1 1200); do grep -q playing "$OUT/soak/sim1.log" 2>/dev/null && break; sleep 0.05; done
sleep 2.0
cp "/proc/$PID/smaps" "$OUT/a.smaps"
for t in /proc/"$PID"/task/*; do echo "$(basename "$t") $(cat "$t/comm")"; done >"$OUT/threads.txt"
for _ in $(seq 1 2400); do grep -q "calib-sim: done" "$OUT/soak/sim1.log" 2>/dev/null && break; sleep 0.05; done
cp "/proc/$PID/smaps" "$OUT/b.smaps"
wait "$RUN"
/usr/bin/python3 - "$OUT/a.smaps" "$OUT/b.smaps" <<'PY'
import re, sys
def load(f):
    d, key = {}, None
    for l in open(f):
        if re.match(r'^[0-9a-f]+-[0-9a-f]+ ', l):
            p = l.split(); key = p[0].split('-')[0] + ' ' + (p[5] if len(p) > 5 else '[anon]')
        elif l.startswith('Rss:'):
            d[key] = d.get(key, 0) + int(l.split()[1])
    return d
a, b = load(sys.argv[1]), load(sys.argv[2])
print("resident kB per mapping, 2 s into the play -> its end (mappings that changed):")
for k in sorted(set(a) | set(b)):
    if a.get(k, 0) != b.get(k, 0):
        print(f"  {b.get(k, 0) - a.get(k, 0):+6d} kB  {k}  ({a.get(k, 0)} -> {b.get(k, 0)})")
PY
grep -E "kB growth|soak:" "$OUT/soak.out"
