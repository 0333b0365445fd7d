#!/usr/bin/env bash
# docs/analysis.md's examples, run on a fresh output: a Monte Carlo's
# variants.csv and a SIL demo's monitor logs in one directory, then every
# ```gnuplot block (exit 0, nothing on stderr, its PNG written) and every
# ```python block (exit 0; those that import pandas only if pandas is there).
#   analysis_examples.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$(realpath "$1") SRC=$(realpath "$2")
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
fail=0
"$BUILD/ground/calib-ground" montecarlo --scenario "$SRC/sim/scenarios/table3.toml" --n-st 1 --runs 10 --threads 2 \
  --out "$OUT/out" >"$OUT/mc.log" 2>&1 || { cat "$OUT/mc.log"; echo "FAIL: montecarlo"; exit 1; }
CALIB_DDS_DOMAIN=97 CALIB_DDS_TAG=analysis-$$ SIL_TIMEOUT_S=120 bash "$SRC/tools/sil_demo.sh" --out "$OUT/out" "$BUILD" \
  >"$OUT/sil.log" 2>&1 || { tail -n 30 "$OUT/sil.log"; echo "FAIL: sil_demo"; exit 1; }

# The fenced blocks of one language, one file each: OUT/blocks/<lang>.<n>
mkdir -p "$OUT/blocks"
awk -v dir="$OUT/blocks" '
  /^```/ && !inside { lang = substr($0, 4); if (lang == "gnuplot" || lang == "python") { n[lang]++; file = dir "/" lang "." n[lang]; inside = 1; next } }
  /^```/ && inside { inside = 0; close(file); next }
  inside { print > file }' "$SRC/docs/analysis.md"
count=0
cd "$OUT/out" || exit 1
for b in "$OUT"/blocks/gnuplot.*; do
  count=$((count + 1))
  png=$(sed -n "s/^set output '\(.*\)'$/\1/p" "$b")
  rm -f "$png"
  if gnuplot "$b" 2>"$OUT/gp.err" && [ ! -s "$OUT/gp.err" ] && [ -s "$png" ]; then
    echo "ok: $(basename "$b") -> $png"
  else
    echo "FAIL: $(basename "$b") ($png):"; cat "$OUT/gp.err"; fail=1
  fi
done
for b in "$OUT"/blocks/python.*; do
  count=$((count + 1))
  if grep -q "import pandas" "$b" && ! python3 -c "import pandas" 2>/dev/null; then
    echo "skipped: $(basename "$b") (pandas is not installed)"
    continue
  fi
  if python3 "$b" >"$OUT/py.out" 2>&1; then
    echo "ok: $(basename "$b")"; sed 's/^/    /' "$OUT/py.out"
  else
    echo "FAIL: $(basename "$b"):"; cat "$OUT/py.out"; fail=1
  fi
done
[ "$count" -ge 5 ] || { echo "FAIL: found $count example blocks in docs/analysis.md (want 5)"; fail=1; }
[ "$fail" = 0 ] && echo "analysis examples: OK"
exit "$fail"
