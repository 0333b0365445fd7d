#!/usr/bin/env bash
# calib-ground solve on malformed data sets: each case exits 1 with
# "file:line:column: what" on stderr (docs/data-format.md); export -> solve
# of a good set exits 0. Usage: dataset_errors.sh CALIB_GROUND EXAMPLE_DIR
set -u
ground=$1
example=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0

# case NAME FILE SED_SCRIPT EXPECTED_MESSAGE
case_() {
  local name=$1 file=$2 script=$3 want=$4
  local dir="$work/$name"
  cp -r "$example" "$dir"
  sed -i "$script" "$dir/$file"
  "$ground" solve "$dir" --out "$work/$name-out" --no-plot >"$work/$name.out" 2>"$work/$name.err"
  local rc=$?
  if [[ $rc -ne 1 ]] || ! grep -qF -- "$dir/$want" "$work/$name.err"; then
    echo "FAIL $name: exit $rc (want 1), stderr:"; cat "$work/$name.err"; echo "  wanted: $dir/$want"
    failures=$((failures + 1))
  else
    echo "ok   $name: $(cat "$work/$name.err")"
  fi
}

case_ missing_column gps.csv '2s/,v_itrs_z_m_s$//' "gps.csv:2:"
case_ misnamed_column star_tracker.csv '2s/q_gcrs_e_w/q_w/' "star_tracker.csv:2:16: unknown column 'q_w'"
case_ non_number gps.csv '5s/^\([^,]*\),[^,]*,/\1,12.5m,/' "gps.csv:5:"
case_ nan centroids.csv '7s/,[^,]*,\([^,]*\)$/,nan,\1/' "centroids.csv:7:"
case_ non_unit_quaternion star_tracker.csv '10s/^\([^,]*\),0,[^,]*,/\1,0,0.9,/' "star_tracker.csv:10:"
case_ time_backwards gps.csv '20s/^[^,]*,/1.5,/' "gps.csv:20:1: time goes backwards"
case_ duplicate_row star_tracker.csv '4d;3p' "star_tracker.csv:4:1: duplicate row"
case_ unknown_marker centroids.csv '3s/^\([^,]*\),\([^,]*\),[^,]*,/\1,\2,999,/' "centroids.csv:3:"
for name in non_number nan non_unit_quaternion unknown_marker; do
  grep -q "not a number\|not a finite number\|not a unit quaternion\|unknown marker 999" "$work/$name.err" ||
    { echo "FAIL $name: message"; failures=$((failures + 1)); }
done

# A good set: export, then solve.
if ! "$ground" export --scenario "$example/../../../sim/scenarios/table3.toml" --variant 1 --out "$work/good" >/dev/null ||
   ! "$ground" solve "$work/good" --out "$work/good-out" --no-plot >"$work/good.out" ||
   ! grep -q "^read $work/good: .* star-tracker rows" "$work/good.out"; then
  echo "FAIL export -> solve"; failures=$((failures + 1))
fi
[[ $failures -eq 0 ]] && echo "all data-set cases as expected"
exit $((failures > 0))
