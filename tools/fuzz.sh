#!/usr/bin/env bash
# A longer fuzzing run of one harness of tests/fuzz (docs/testing.md
# "Fuzzing"): builds it with clang, libFuzzer, AddressSanitizer and UBSan in
# build-fuzz/, then fuzzes for SECONDS from the checked-in corpus. New inputs
# go to build-fuzz/corpus/NAME (not the repository); a crash leaves its input
# in build-fuzz/ (crash-*) and fails the script.
#
#   bash tools/fuzz.sh NAME [SECONDS] [JOBS]     NAME: task_inputs | dds_messages | scenario | dataset
#   bash tools/fuzz.sh NAME --merge              minimise build-fuzz/corpus/NAME into tests/fuzz/corpus/NAME
set -euo pipefail
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
NAME=${1:?usage: fuzz.sh task_inputs|dds_messages|scenario|dataset [SECONDS|--merge]}
ARG=${2:-60}
B=$REPO/build-fuzz
cmake -S "$REPO" -B "$B" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCALIB_FUZZ=ON \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$B" --target "fuzz_$NAME" -j"$(nproc)"
FUZZER=$B/tests/fuzz/fuzz_$NAME
SEEDS=$REPO/tests/fuzz/corpus/$NAME
WORK=$B/corpus/$NAME
mkdir -p "$WORK"
cd "$B"
if [ "$ARG" = "--merge" ]; then
  "$FUZZER" -merge=1 "$SEEDS" "$WORK"
  exit 0
fi
# -print_final_stats: the number of executions and the coverage reached.
"$FUZZER" -max_total_time="$ARG" -print_final_stats=1 -rss_limit_mb=4096 -timeout=20 "$WORK" "$SEEDS"
