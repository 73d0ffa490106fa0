#!/usr/bin/env bash
# End-to-end: detections from another process (tools/python/push_detections.py,
# standing in for a studio's own detector) arrive over ZeroMQ at stagecapd,
# which replays the session's images and tracks with them. The stream must
# equal offline tracking with the same detections read from the session
# (each view waits up to 5 s for its detection: a loaded machine may connect
# the pusher late, and a frame without its detection would track otherwise).
#
#   external_detections_e2e.sh BIN_DIR SESSION WORK_DIR SOURCE_DIR PORT_BASE
set -euo pipefail
bin="$1"; session="$2"; work="$3"; src="$4"; port="${5:-25755}"
det=$((port + 2))
rm -rf "$work"; mkdir -p "$work"; cd "$work"
frames=$(awk '/^num_frames:/ {print $2}' "$session/session.yaml")
scale="${STAGECAP_TEST_TIME_SCALE:-1}"  # sanitizer builds: longer idle timeout
# A failure must not leave the subscriber or the pusher behind (CTest waits
# for every process holding the test's output).
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
cat > daemon.yaml <<YAML
studio: {name: external}
replay: {session: $session, pacing: consumer}
pipeline: {method: bt_det, detections: external, external_endpoint: 'tcp://127.0.0.1:$det',
           external_timeout_ms: 5000, when_behind: wait}
publish: {endpoint: 'tcp://127.0.0.1:$port'}
control: {endpoint: ''}
YAML
"$bin/stagecap" sub --endpoint "tcp://127.0.0.1:$port" --jsonl streamed.jsonl --idle-timeout $((8 * scale)) \
  --quiet > sub.log 2>&1 &
sub_pid=$!
/usr/bin/python3 "$src/tools/python/push_detections.py" --endpoint "tcp://127.0.0.1:$det" \
  --session "$session" > push.log 2>&1 &
push_pid=$!
sleep 1
"$bin/stagecapd" --config daemon.yaml > daemon.log 2>&1 || { cat daemon.log; exit 1; }
wait $push_pid || { cat push.log; exit 1; }
wait $sub_pid || { cat sub.log; exit 1; }
cat push.log sub.log
got=$(wc -l < streamed.jsonl)
[ "$got" -eq "$frames" ] || { echo "FAIL: $got frames streamed of $frames"; exit 1; }
grep -q "sub: $frames frames (0 searching)" sub.log || { echo "FAIL: frames without a pose"; exit 1; }
# The service smooths its output by default; so does track --smooth.
"$bin/stagecap" track --session "$session" --method bt_det --smooth --out offline.jsonl > track.log 2>&1
"$bin/stagecap" eval --session "$session" --compare offline.jsonl streamed.jsonl | tee eval.txt
/usr/bin/python3 - <<'PY'
import json, math
a = [json.loads(l) for l in open("offline.jsonl")]
b = [json.loads(l) for l in open("streamed.jsonl")]
d = max(math.dist(x["joints"][k], y["joints"][k]) for x, y in zip(a, b) for k in x["joints"])
assert d < 0.005, f"streamed differs from offline by {d * 100:.2f} cm"
print(f"external detections: streamed = offline (max joint difference {d * 1000:.3f} mm)")
PY
echo "external detections e2e: PASSED"
