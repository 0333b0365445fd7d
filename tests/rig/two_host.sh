#!/usr/bin/env bash
# The two-host rig, for real, on one machine (docs/rig.md): two network
# namespaces joined by a veth pair with addresses this test picks; calib-sim
# and the monitor in one "host", calib-task in the other, over the rig profile
# tests/rig/cyclonedds-rig.xml. The estimates must equal, bit for bit, those of
# the same run over loopback (tools/sil_demo.sh).
#
#   two_host.sh BUILD_DIR OUT_DIR [PKI_DIR]
#
# With PKI_DIR (tools/security/make_test_pki.sh) every process of the rig runs
# with DDS Security (CALIB_DDS_SECURITY, docs/security.md); the reference stays
# the plain loopback run: security must not change a number.
#
# Exit 0 pass, 1 fail, 77 skipped (namespaces cannot be made: not root, no
# CAP_NET_ADMIN). The namespaces are deleted at the end, also on failure; no
# process ever sees the machine's real interfaces (a namespace has only its
# own lo and its veth end).
set -uo pipefail
BUILD=$(cd "$1" && pwd)
OUT=$2
PKI=${3:-}
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
TASK=$BUILD/fsw/app/calib-task
SIM=$BUILD/sim/dds/calib-sim
GROUND=$BUILD/ground/calib-ground
SCENARIO=$REPO/sim/scenarios/table3.toml
RIG_CONFIG=file://$REPO/tests/rig/cyclonedds-rig.xml
DOMAIN=43
TIMEOUT_S=240
rm -rf "$OUT"; mkdir -p "$OUT"

NS_A=calib-rig-a-$$ NS_B=calib-rig-b-$$
VETH_A=crig$$a VETH_B=crig$$b
# A /30 of our own; the namespaces have their own routing tables, so it cannot
# clash with the machine's networks.
OCTET=$(( $$ % 250 + 1 ))
ADDR_A=10.254.$OCTET.1 ADDR_B=10.254.$OCTET.2

PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  sleep 0.3
  for p in "${PIDS[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  ip netns del "$NS_A" 2>/dev/null || true
  ip netns del "$NS_B" 2>/dev/null || true
}
trap cleanup EXIT INT TERM

# The rig's "hosts". Where a step cannot be done here (not root, no
# CAP_NET_ADMIN, no veth support) the test is skipped, saying which step.
setup_step() {
  local err
  if ! err=$("$@" 2>&1); then
    echo "SKIP: cannot build the two-host rig here: '$*' failed: $err"
    exit 77
  fi
}
setup_step ip netns add "$NS_A"
setup_step ip netns add "$NS_B"
setup_step ip link add "$VETH_A" type veth peer name "$VETH_B"
setup_step ip link set "$VETH_A" netns "$NS_A"
setup_step ip link set "$VETH_B" netns "$NS_B"
setup_step ip -n "$NS_A" addr add "$ADDR_A/30" dev "$VETH_A"
setup_step ip -n "$NS_B" addr add "$ADDR_B/30" dev "$VETH_B"
for ns in "$NS_A" "$NS_B"; do setup_step ip -n "$ns" link set lo up; done
setup_step ip -n "$NS_A" link set "$VETH_A" up
setup_step ip -n "$NS_B" link set "$VETH_B" up
echo "rig: $NS_A ($VETH_A $ADDR_A: sim, monitor) <-> $NS_B ($VETH_B $ADDR_B: task)${PKI:+, DDS Security ($PKI)}"

# host NS VETH SELF PEER: the environment of a rig process in namespace NS.
on_host() {
  local ns=$1 veth=$2 self=$3 peer=$4; shift 4
  ip netns exec "$ns" env CYCLONEDDS_URI="$RIG_CONFIG" CALIB_RIG_INTERFACE="$veth" CALIB_RIG_SELF="$self" \
    CALIB_RIG_PEER="$peer" CALIB_DDS_TAG="two-host-$$" CALIB_DDS_SECURITY="$PKI" "$@"
}
on_host "$NS_B" "$VETH_B" "$ADDR_B" "$ADDR_A" "$TASK" --domain $DOMAIN --idle-timeout-s 60 >"$OUT/task.log" 2>&1 &
TASK_PID=$!; PIDS+=("$TASK_PID")
on_host "$NS_A" "$VETH_A" "$ADDR_A" "$ADDR_B" "$GROUND" monitor --domain $DOMAIN --out "$OUT/rig" --timeout 60 \
  >"$OUT/monitor.log" 2>&1 &
MON_PID=$!; PIDS+=("$MON_PID")
on_host "$NS_A" "$VETH_A" "$ADDR_A" "$ADDR_B" "$SIM" --domain $DOMAIN --scenario "$SCENARIO" --variant 0 \
  --wait-monitors 1 --discovery-timeout-s 60 >"$OUT/sim.log" 2>&1 &
SIM_PID=$!; PIDS+=("$SIM_PID")

deadline=$((SECONDS + TIMEOUT_S))
for pid in "$SIM_PID" "$TASK_PID" "$MON_PID"; do
  while kill -0 "$pid" 2>/dev/null && [ "$SECONDS" -lt "$deadline" ]; do sleep 0.2; done
done
wait "$SIM_PID"; RC_SIM=$?
wait "$TASK_PID"; RC_TASK=$?
wait "$MON_PID"; RC_MON=$?
# Packets the task's end sent over the veth: the run really crossed "hosts".
TX_B=$(ip -n "$NS_B" -s -j link show "$VETH_B" | sed -n 's/.*"tx":{"bytes":[0-9]*,"packets":\([0-9]*\).*/\1/p')
echo "rig run: exit codes sim $RC_SIM, task $RC_TASK, monitor $RC_MON; $VETH_B sent ${TX_B:-?} packets"
if [ "$RC_SIM" -ne 0 ] || [ "$RC_TASK" -ne 0 ] || [ "$RC_MON" -ne 0 ]; then
  tail -n 20 "$OUT/sim.log" "$OUT/task.log" "$OUT/monitor.log"
  echo "FAIL: the rig run did not end cleanly"
  exit 1
fi
if [ -z "$TX_B" ] || [ "$TX_B" -lt 1000 ]; then
  echo "FAIL: the task's veth end sent ${TX_B:-no} packets: the run did not cross the veth pair"
  exit 1
fi

# The same run over loopback, the reference.
SIL_OUT=$OUT/loopback CALIB_DDS_DOMAIN=$DOMAIN bash "$REPO/tools/sil_demo.sh" "$BUILD" >"$OUT/loopback.log" 2>&1
RC_LO=$?
if [ "$RC_LO" -ne 0 ]; then tail -n 30 "$OUT/loopback.log"; echo "FAIL: loopback reference run failed"; exit 1; fi

# Every estimate, every digit, but the run id (drawn at random per run) and the
# provenance comments ('#' lines: command lines and times differ).
grep -v '^#' "$OUT/rig/estimates.csv" | cut -d, -f2- >"$OUT/rig.est"
grep -v '^#' "$OUT/loopback/estimates.csv" | cut -d, -f2- >"$OUT/loopback.est"
N=$(($(wc -l <"$OUT/rig.est") - 1))
if [ "$N" -lt 1 ] || ! cmp -s "$OUT/rig.est" "$OUT/loopback.est"; then
  diff "$OUT/rig.est" "$OUT/loopback.est" | head -n 10
  echo "FAIL: the two-host estimates ($N) differ from the loopback run's"
  exit 1
fi
echo "PASS: $N estimates over the two-host rig equal the loopback run's bit for bit"
grep -A 6 '^final estimate' "$OUT/monitor.log" || true
