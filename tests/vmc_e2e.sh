#!/usr/bin/env bash
# VMC end to end: a simulated session replayed through stagecapd with
# publish.vmc, and the `stagecap vmc` bridge on its ZeroMQ stream, each
# received by liblo's oscdump (a receiver that is not ours); vmc_check.py
# checks every bone of every frame against `stagecap sub`'s joints.
# Then the bad inputs: an unknown VMC host (the daemon keeps publishing on
# ZeroMQ; the bridge exits 1 naming it), a malformed destination.
#
#   vmc_e2e.sh BIN_DIR SESSION WORK_DIR SOURCE_DIR [PORT_BASE]
set -euo pipefail
# STAGECAP_TEST_TIME_SCALE (integer, default 1; scripts/test.sh sets it for
# sanitizer builds): the receivers' idle timeouts stretch by it.
scale="${STAGECAP_TEST_TIME_SCALE:-1}"
bin="$1"; session="$2"; work="$3"; src="$4"; port="${5:-27655}"
osc_daemon=$((port + 1)); osc_bridge=$((port + 2))
if ! command -v oscdump >/dev/null; then
  echo "SKIPPED: oscdump (Debian liblo-tools) is not installed (scripts/setup.sh --with-test-tools)"
  exit 0
fi
rm -rf "$work"; mkdir -p "$work"; cd "$work"
frames=$(awk '/^num_frames:/ {print $2}' "$session/session.yaml")
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
write_config() {  # $1: VMC host
  cat > daemon.yaml <<YAML
studio: {name: vmc_e2e}
replay: {session: $session, pacing: consumer}
pipeline: {method: full, detections: session, when_behind: wait}
publish: {endpoint: 'tcp://127.0.0.1:$port', vmc: {host: $1, port: $osc_daemon}}
control: {endpoint: ''}
status_interval_s: 2
YAML
}

write_config 127.0.0.1
oscdump -L "$osc_daemon" > dump_daemon.txt 2> oscdump_daemon.log & pids+=($!)
oscdump -L "$osc_bridge" > dump_bridge.txt 2> oscdump_bridge.log & pids+=($!)
"$bin/stagecap" vmc --endpoint "tcp://127.0.0.1:$port" --to "127.0.0.1:$osc_bridge" \
  --idle-timeout $((4 * scale)) > bridge.log 2>&1 & bridge=$!
"$bin/stagecap" sub --endpoint "tcp://127.0.0.1:$port" --jsonl streamed.jsonl --idle-timeout $((4 * scale)) \
  --quiet > sub.log 2>&1 & sub=$!
sleep 1  # subscribers and receivers up before the first frame
"$bin/stagecapd" --config daemon.yaml > daemon.log 2>&1 || { echo "FAIL: stagecapd"; cat daemon.log; exit 1; }
wait $bridge || { echo "FAIL: stagecap vmc"; cat bridge.log; exit 1; }
wait $sub || { echo "FAIL: stagecap sub"; cat sub.log; exit 1; }
sleep 0.5
cat bridge.log
grep -q "VMC sent $frames (failed 0)" daemon.log || { echo "FAIL: daemon VMC accounting"; tail -3 daemon.log; exit 1; }
grep -q "$frames frames received (0 searching), $frames sent" bridge.log || { echo "FAIL: bridge accounting"; exit 1; }
/usr/bin/python3 "$src/tests/vmc_check.py" dump_daemon.txt streamed.jsonl "$frames" dump_bridge.txt

# An unknown VMC host: the daemon says so, keeps tracking and publishing.
write_config no-such-host.invalid
"$bin/stagecap" sub --endpoint "tcp://127.0.0.1:$port" --jsonl unknown_host.jsonl --idle-timeout $((4 * scale)) \
  --quiet > sub2.log 2>&1 & sub=$!
sleep 1
"$bin/stagecapd" --config daemon.yaml > daemon_unknown.log 2>&1 || { echo "FAIL: stagecapd stopped on an unknown VMC host"; cat daemon_unknown.log; exit 1; }
wait $sub || true
grep -q "cannot resolve 'no-such-host.invalid'.*the ZeroMQ stream goes on" daemon_unknown.log || {
  echo "FAIL: no clear VMC error"; cat daemon_unknown.log; exit 1; }
grep -q "published $frames, dropped 0" daemon_unknown.log || { echo "FAIL: ZeroMQ stream stopped"; exit 1; }
[ "$(wc -l < unknown_host.jsonl)" -eq "$frames" ] || { echo "FAIL: frames lost on ZeroMQ"; exit 1; }
echo "unknown VMC host: stagecapd published all $frames frames and said: $(grep -o "VMC output.*resolve[^;]*" daemon_unknown.log | head -1)"

# The bridge: an unknown host and a bad destination are errors naming them.
set +e
"$bin/stagecap" vmc --endpoint "tcp://127.0.0.1:$port" --to no-such-host.invalid:39539 > bad1.log 2>&1; rc1=$?
"$bin/stagecap" vmc --endpoint "tcp://127.0.0.1:$port" --to 127.0.0.1:99999 > bad2.log 2>&1; rc2=$?
set -e
[ $rc1 -ne 0 ] && grep -q "no-such-host.invalid" bad1.log || { echo "FAIL: bridge, unknown host"; cat bad1.log; exit 1; }
[ $rc2 -ne 0 ] && grep -q "127.0.0.1:99999" bad2.log || { echo "FAIL: bridge, bad port"; cat bad2.log; exit 1; }
echo "bridge errors: $(cat bad1.log) | $(cat bad2.log)"
# A broken stream (tests/stream_proxy.py in front of a looping replay):
# frames before any header, a header of protocol version 2, then the real
# stream, then a changed skeleton. The bridge says each, sends only frames
# it can map, and goes on.
proxy_port=$((port + 3))
cat > loop.yaml <<YAML
studio: {name: vmc_e2e_loop}
replay: {session: $session, pacing: recorded, loop: true}
pipeline: {method: full, detections: session, when_behind: drop}
publish: {endpoint: 'tcp://127.0.0.1:$port'}
control: {endpoint: ''}
exit_at_end: false
YAML
oscdump -L "$osc_bridge" > dump_proxy.txt 2> /dev/null & pids+=($!)
/usr/bin/python3 "$src/tests/stream_proxy.py" --from "tcp://127.0.0.1:$port" \
  --to "tcp://127.0.0.1:$proxy_port" --proto "$src/proto/stagecap.proto" > proxy.log 2>&1 & proxy=$!
"$bin/stagecap" vmc --endpoint "tcp://127.0.0.1:$proxy_port" --to "127.0.0.1:$osc_bridge" \
  --idle-timeout $((3 * scale)) > bridge_broken.log 2>&1 & bridge=$!
sleep 1
"$bin/stagecapd" --config loop.yaml > daemon_loop.log 2>&1 & daemon=$!; pids+=($daemon)
wait $proxy || { echo "FAIL: proxy"; cat proxy.log; exit 1; }
wait $bridge || { echo "FAIL: bridge on the broken stream"; cat bridge_broken.log; exit 1; }
kill -TERM $daemon; wait $daemon || true
cat proxy.log bridge_broken.log
grep -q "waiting for the stream header" bridge_broken.log || { echo "FAIL: no word on the missing header"; exit 1; }
grep -q "speaks stream protocol version 2; this stagecap reads version 1" bridge_broken.log || {
  echo "FAIL: no word on the protocol version"; exit 1; }
grep -q "skeleton changed" bridge_broken.log || { echo "FAIL: no word on the changed skeleton"; exit 1; }
sent=$(grep -o "[0-9]* sent to" bridge_broken.log | awk '{print $1}')
unusable=$(grep -o "[0-9]* frames without a usable header" bridge_broken.log | awk '{print $1}')
[ "$sent" -gt 10 ] && [ "$unusable" -gt 10 ] || { echo "FAIL: sent $sent, unusable $unusable"; exit 1; }
echo "vmc e2e: PASSED"
