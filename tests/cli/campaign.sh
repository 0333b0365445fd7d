#!/usr/bin/env bash
# calib-ground campaign on two revolutions (campaign_smoke.toml), one run: it
# runs, prints every method's row and the fit, and writes its three files;
# the same scenario exported and solved writes every method's track.
set -euo pipefail
ground=$1
src=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$ground" campaign --scenario "$src/sim/scenarios/campaign_smoke.toml" --runs 1 --rw 0.2 20 --harmonic 10 --harmonic-rw 0 0.2 \
  --harmonic-rate 0 20 --out "$out" > "$out/stdout.txt"
for row in smoother fit constant "W=0.001" "W=0.01" "rw=0.2" "rw=20" "h=10 " "h=10+rw=0.2 " "h=10+rate=20 " "h=10+rw=0.2+rate=20 " \
  "c2 cos 1"; do
  grep -q "^ *$row" "$out/stdout.txt" || { echo "missing row $row"; cat "$out/stdout.txt"; exit 1; }
done
for f in campaign.txt track.csv track.png; do
  test -s "$out/$f" || { echo "missing $f"; exit 1; }
done
# The harmonic filter is in the track (and so in the plot).
grep -q "^h=10+rw=0.2+rate=20," "$out/track.csv" || { echo "no harmonic track"; exit 1; }
grep -q "h=10+rw=0.2+rate=20 +-3 sigma" "$out/track.png.gp" || { echo "harmonic filter not plotted"; exit 1; }
# A moving truth exported and solved: every method's track beside truth_theta.csv, and its plot.
"$ground" export --scenario "$src/sim/scenarios/campaign_smoke.toml" --variant 0 --out "$out/set" > /dev/null
"$ground" solve "$out/set" --out "$out/solved" > "$out/solve.txt"
grep -q "wrote $out/solved_track.csv $out/solved_track.png" "$out/solve.txt" || { cat "$out/solve.txt"; exit 1; }
test -s "$out/solved_track.png" || { echo "missing solved_track.png"; exit 1; }
for m in onboard lsq_iterated; do
  n=$(grep -c "^$m," "$out/solved_track.csv" || true)
  test "$n" = 120 || { echo "$m: $n track rows, want 120 (one per image)"; exit 1; }
done
grep -q "onboard +-3 sigma" "$out/solved_track.png.gp" || { echo "onboard track not plotted"; exit 1; }
"$ground" solve "$out/set" --out "$out/solved_np" --no-plot > /dev/null
test -s "$out/solved_np_track.csv" && test ! -e "$out/solved_np_track.png" || { echo "--no-plot: CSV only"; exit 1; }
# A harmonic prior must be positive.
if "$ground" campaign --scenario "$src/sim/scenarios/campaign_smoke.toml" --runs 1 --harmonic 0 2> "$out/err.txt"; then
  echo "zero harmonic prior accepted"; exit 1
fi
# A bad scenario key is an error with file:line, exit 1.
sed 's/harmonic1_phase_deg/harmonic1_phase/' "$src/sim/scenarios/campaign_smoke.toml" > "$out/bad.toml"
if "$ground" campaign --scenario "$out/bad.toml" --runs 1 2> "$out/err.txt"; then echo "bad key accepted"; exit 1; fi
grep -q "bad.toml:[0-9]*: misalignment.motion.harmonic1_phase: unknown key" "$out/err.txt" || { cat "$out/err.txt"; exit 1; }
echo ok
