#!/usr/bin/env bash
# One output convention (docs/analysis.md): every calib-ground subcommand that
# writes files takes --out DIR and writes fixed names inside it, each file with
# its provenance (the CSVs' '#' lines, the JSONs' "provenance"), naming the
# scenario file by the SHA-256 of its bytes (checked against sha256sum). The
# former spellings (--json FILE, monitor --out-dir) still work.
#   outputs.sh CALIB_GROUND SOURCE_DIR
set -uo pipefail
GROUND=$(realpath "$1") SRC=$2
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
fail=0
check() {  # check DESCRIPTION COMMAND...: the command must succeed
  local what=$1; shift
  if "$@"; then echo "ok: $what"; else echo "FAIL: $what"; fail=1; fi
}
T3=$SRC/sim/scenarios/table3.toml
SHA=$(sha256sum "$T3" | cut -d" " -f1)
provenance_csv() {  # provenance_csv FILE SUBCOMMAND: the record before the header, with the scenario's hash
  head -n 1 "$1" | grep -qx '# program: calib-ground' &&
    grep -q "^# command_line: .*calib-ground $2 " "$1" &&
    grep -qx "# scenario_sha256: $SHA" "$1" &&
    grep -qE '^# started_utc: [0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3}Z$' "$1" &&
    grep -qE '^# wall_s: [0-9]+\.[0-9]{3}$' "$1" &&
    grep -qE '^# git_hash: ([0-9a-f]{40}|unknown)$' "$1" &&
    [ "$(grep -v '^#' "$1" | head -n 1 | cut -c1-5)" != "" ]
}
provenance_json() {  # provenance_json FILE
  python3 - "$1" "$SHA" <<'PY'
import json, re, sys
p = json.load(open(sys.argv[1]))["provenance"]
ok = (p["program"] == "calib-ground" and p["scenario_sha256"] == sys.argv[2] and p["wall_s"] >= 0
      and re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z", p["started_utc"]) and p["version"]
      and p["command_line"].split()[1] in ("paper", "montecarlo"))
sys.exit(0 if ok else 1)
PY
}
rows_per_variant() {  # rows_per_variant FILE N: N data rows below the header, as many cells as header names
  awk -F, -v n="$2" '/^#/ {next} !h {h = NF; next} {rows++; if (NF != h) bad = 1} END {exit !(rows == n && !bad)}' "$1"
}

"$GROUND" paper --table 3 --runs 2 --threads 2 --out "$OUT/paper" >"$OUT/paper.log" 2>&1
check "paper --out: summary.json, variants.csv" test -s "$OUT/paper/summary.json" -a -s "$OUT/paper/variants.csv"
check "paper: summary.json provenance" provenance_json "$OUT/paper/summary.json"
check "paper: variants.csv provenance" provenance_csv "$OUT/paper/variants.csv" paper
check "paper: a row per variant and tracker count (2 x 2)" rows_per_variant "$OUT/paper/variants.csv" 4
check "paper: variants.csv names the seed" grep -qx '# seed: 1' "$OUT/paper/variants.csv"

"$GROUND" montecarlo --scenario "$T3" --runs 2 --n-st 1 --ablation --threads 2 --out "$OUT/ablation" >"$OUT/ab.log" 2>&1
check "montecarlo --ablation --out: variants.csv" rows_per_variant "$OUT/ablation/variants.csv" 2
check "montecarlo: variants.csv provenance" provenance_csv "$OUT/ablation/variants.csv" montecarlo

"$GROUND" montecarlo --scenario "$T3" --runs 2 --n-st 1 --threads 2 --json "$OUT/former.json" >"$OUT/former.log" 2>&1
check "montecarlo --json FILE (former spelling): the rows" provenance_json "$OUT/former.json"

"$GROUND" convergence --out "$OUT/conv" >"$OUT/conv.log" 2>&1
check "convergence --out: convergence.csv, .png" test -s "$OUT/conv/convergence.csv" -a -s "$OUT/conv/convergence.png"
check "convergence: convergence.csv provenance" provenance_csv "$OUT/conv/convergence.csv" convergence
(cd "$OUT" && mkdir -p cwd && cd cwd && "$GROUND" convergence >/dev/null 2>&1)
check "convergence: default --out . (the working directory)" test -s "$OUT/cwd/convergence.csv"

# The monitor alone (no sim, no task): it times out (exit 2) and writes its logs anyway.
export CALIB_DDS_TAG=cli-outputs-$$
for spelling in --out --out-dir; do
  timeout 30 "$GROUND" monitor --domain 9 --timeout 0.2 --no-plot "$spelling" "$OUT/mon$spelling" >"$OUT/mon.log" 2>&1
  rc=$?
  check "monitor $spelling DIR: exit 2 (timeout), logs written" test "$rc" = 2 -a -s "$OUT/mon$spelling/health.csv"
done
check "monitor: summary.json provenance (no scenario yet: empty hash)" python3 -c "
import json, sys; p = json.load(open('$OUT/mon--out/summary.json'))['provenance']
sys.exit(0 if p['scenario_sha256'] == '' and p['program'] == 'calib-ground' else 1)"

[ "$fail" = 0 ] && echo "outputs: OK"
exit "$fail"
