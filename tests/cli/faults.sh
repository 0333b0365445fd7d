#!/usr/bin/env bash
# calib-ground faults (docs/reliability.md "Fault campaigns"), and the other
# subcommands' handling of a scenario's [faults] section: convergence applies
# it (the stream calib-sim plays), paper, montecarlo and export refuse it
# (exit 1, naming the file and the section) instead of dropping it silently.
#   faults.sh CALIB_GROUND SOURCE_DIR
set -uo pipefail
GROUND=$(realpath "$1") SRC=$2
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
fail=0
ok() { echo "ok: $1"; }
bad() { echo "FAIL: $1"; fail=1; }
F3=$SRC/sim/scenarios/faults_table3.toml
T3=$SRC/sim/scenarios/table3.toml
SHA=$(sha256sum "$F3" | cut -d" " -f1)

# The campaign: a row per fault, the goal's verdict, faults.json with its provenance.
"$GROUND" faults --scenario "$F3" --runs 2 --threads 2 --out "$OUT/camp" >"$OUT/camp.log" 2>&1
rc=$?
if [ "$rc" -eq 0 ]; then ok "faults: exit 0"; else bad "faults: exit $rc"; cat "$OUT/camp.log"; fi
for row in clean centroid_outlier misidentified tracker_dropout tracker_stuck gps_outage gps_jump duplicate reorder \
           late timestamp_jitter nan goal all; do
  grep -q "^| $row | " "$OUT/camp.log" || bad "faults: no row '$row'"
done
grep -qE "^goal \(sigma within 10 % of the clean run, NEES in its band\): (met|NOT met)$" "$OUT/camp.log" \
  && ok "faults: the goal's verdict" || bad "faults: no goal verdict"
python3 - "$OUT/camp/faults.json" "$SHA" <<'PY' && ok "faults: faults.json, every row, provenance" || bad "faults: faults.json"
import json, sys
j = json.load(open(sys.argv[1]))
p = j["provenance"]
names = [r["name"] for r in j["rows"]]
ok = (p["program"] == "calib-ground" and p["scenario_sha256"] == sys.argv[2]
      and p["command_line"].split()[1] == "faults" and j["runs"] == 2 and j["seed"] == 1
      and isinstance(j["clean"], dict) and "goal" in names and "all" in names and "nan" in names)
sys.exit(0 if ok else 1)
PY
# The same command twice gives the same table (seeded; threads do not matter).
"$GROUND" faults --scenario "$F3" --runs 2 --threads 1 >"$OUT/again.log" 2>&1
if diff <(grep '^|' "$OUT/camp.log") <(grep '^|' "$OUT/again.log") >/dev/null; then ok "faults: reproducible"
else bad "faults: two runs differ"; fi

# expect_exit CODE STDERR_NAMES COMMAND...
expect_exit() {
  local code=$1 names=$2; shift 2
  timeout 120 "$@" >"$OUT/out" 2>"$OUT/err"
  local rc=$?
  if [ "$rc" -ne "$code" ] || ! grep -qF -- "$names" "$OUT/err"; then
    bad "${*:2}: exit $rc (want $code, stderr naming '$names')"; head -n 3 "$OUT/err"
  else
    ok "refused: ${*:2}"
  fi
}
expect_exit 1 "its [faults] section enables no fault" "$GROUND" faults --scenario "$T3" --runs 2
expect_exit 2 "--start-s" "$GROUND" faults --scenario "$F3" --start-s nan
expect_exit 2 "--start-s" "$GROUND" faults --scenario "$F3" --start-s -1
expect_exit 2 "--runs" "$GROUND" faults --scenario "$F3" --runs 1
expect_exit 2 "--scenario" "$GROUND" faults --runs 2
expect_exit 1 "$F3: [faults]: calib-ground montecarlo does not inject faults" \
  "$GROUND" montecarlo --scenario "$F3" --runs 2 --n-st 1
expect_exit 1 "$F3: [faults]: calib-ground export does not inject faults" \
  "$GROUND" export --scenario "$F3" --out "$OUT/set"
[ -e "$OUT/set" ] && bad "export: wrote a data set for a faulted scenario"

# paper reads the scenarios of its own data directory: an installed tree whose
# table3.toml was given a [faults] section.
mkdir -p "$OUT/prefix/bin" "$OUT/prefix/share/calib/config" "$OUT/prefix/share/calib/scenarios"
cp "$GROUND" "$OUT/prefix/bin/calib-ground"
cp "$SRC/config/cyclonedds.xml" "$OUT/prefix/share/calib/config/"
{ cat "$T3"; printf '\n[faults]\ncentroid_outlier_fraction = 0.05\n'; } >"$OUT/prefix/share/calib/scenarios/table3.toml"
expect_exit 1 "/share/calib/scenarios/table3.toml: [faults]: calib-ground paper does not inject faults" \
  "$OUT/prefix/bin/calib-ground" paper --table 3 --runs 2

# convergence applies the section: the faulted run says so and differs from the clean one.
"$GROUND" convergence --scenario "$F3" --out "$OUT/conv_f" >"$OUT/conv_f.log" 2>&1 || bad "convergence (faults): failed"
"$GROUND" convergence --scenario "$T3" --seed 1 --out "$OUT/conv_c" >"$OUT/conv_c.log" 2>&1 || bad "convergence (clean): failed"
grep -qE ", [1-9][0-9]* faults injected: " "$OUT/conv_f.log" && ok "convergence: the faults are applied and counted" \
  || { bad "convergence: no faults injected"; cat "$OUT/conv_f.log"; }
grep -qE "^# faults_injected: [1-9][0-9]*$" "$OUT/conv_f/convergence.csv" && ok "convergence: convergence.csv says so" \
  || bad "convergence.csv: no faults_injected note"
grep -q "faults injected" "$OUT/conv_c.log" && bad "convergence: a clean scenario reports faults"

[ "$fail" = 0 ] && echo "faults: OK"
exit "$fail"
