#!/usr/bin/env bash
# Campaign timings of docs/performance.md ("Campaigns"): the Monte Carlo of
# Table 3 with all 16 markers, 300 variants, and the five paper tables at 1000
# variants each, REPEATS times (default 3), wall and user CPU time of each run
# and the load average before it (the machine may be shared: user time is the
# figure that does not depend on the others' load).
#   tools/campaign_timing.sh build [REPEATS]
# Output files go to a temporary folder, removed at the end.
set -euo pipefail
BUILD=$(cd "${1:-build}" && pwd)
REPEATS=${2:-3}
G=$BUILD/ground/calib-ground
cd "$(dirname "$0")/.."
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
timed() {  # label, command...
  local label=$1
  shift
  local load
  load=$(cut -d' ' -f1 /proc/loadavg)
  /usr/bin/time -f "%e %U" -o "$OUT/time" "$@" > /dev/null 2> "$OUT/stderr" || { cat "$OUT/stderr"; exit 1; }
  read -r wall user < "$OUT/time"
  printf '%-34s wall %7.1f s  user %7.1f s  (load before %s)\n' "$label" "$wall" "$user" "$load"
}
for ((r = 1; r <= REPEATS; ++r)); do
  echo "run $r of $REPEATS"
  timed "montecarlo table3_all16 --runs 300" "$G" montecarlo --scenario sim/scenarios/table3_all16.toml --runs 300 --out "$OUT/mc"
  start=$(date +%s.%N)
  for t in 1 2 3 4 5; do
    timed "paper --table $t --runs 1000" "$G" paper --table "$t" --runs 1000 --out "$OUT/t$t"
  done
  printf '%-34s wall %7.1f s\n' "five tables, 1000 variants each" "$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')"
done
