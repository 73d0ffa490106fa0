#!/usr/bin/env bash
# End-to-end: a simulated session replayed through stagecapd, received by
# `stagecap sub --jsonl --bvh` and by the Python subscriber (generated from
# the .proto alone), evaluated against ground truth and against offline
# `stagecap track` on the same session.
#
#   service_e2e.sh BIN_DIR SESSION WORK_DIR SOURCE_DIR [METHOD] [PORT_BASE]
#
# Checks: every frameset of the session yields one message (or is counted as
# dropped: with when_behind=wait none is), the streamed table equals the
# offline one (same inputs, same tracker), the Python subscriber decodes all
# frames with the 19 joints, malformed control requests get error replies,
# and the BVH has one frame per tracked frame.
#
# STAGECAP_TEST_TIME_SCALE (integer, default 1; scripts/test.sh sets it for
# sanitizer builds) stretches the subscribers' idle timeouts and the control
# requests' reply timeout.
set -euo pipefail
bin="$1"; session="$2"; work="$3"; src="$4"; method="${5:-full}"; port="${6:-25655}"
scale="${STAGECAP_TEST_TIME_SCALE:-1}"
idle=$((8 * scale)); ctl_ms=$((2000 * scale))
# A failure must not leave the subscribers or the daemon behind: CTest waits
# for every process holding the test's output, and they would hold its ports.
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
ctl=$((port + 1))
rm -rf "$work"; mkdir -p "$work"; cd "$work"
frames=$(awk '/^num_frames:/ {print $2}' "$session/session.yaml")
cat > daemon.yaml <<YAML
studio: {name: e2e}
replay: {session: $session, pacing: consumer}
pipeline: {method: $method, detections: session, when_behind: wait}
publish: {endpoint: 'tcp://127.0.0.1:$port'}
control: {endpoint: 'tcp://127.0.0.1:$ctl'}
status_interval_s: 2
# Stays up after the replay (the control checks below must not race a fast
# tracker to the end of the session); the test shuts it down.
exit_at_end: false
YAML
"$bin/stagecap" sub --endpoint "tcp://127.0.0.1:$port" --jsonl streamed.jsonl --bvh streamed.bvh \
  --idle-timeout $idle --quiet > sub.log 2>&1 &
sub_pid=$!
/usr/bin/python3 "$src/tools/python/stagecap_subscribe.py" --endpoint "tcp://127.0.0.1:$port" \
  --idle-timeout $idle --json py.json > py.log 2>&1 &
py_pid=$!
sleep 1  # both subscribers connected before the first frame
"$bin/stagecapd" --config daemon.yaml > daemon.log 2>&1 &
d_pid=$!
# Control while it runs: a malformed request is answered with an error.
sleep 1.5
"$bin/stagecap" ctl --timeout-ms $ctl_ms --endpoint "tcp://127.0.0.1:$ctl" fly > ctl_bad.json 2>&1 && {
  echo "FAIL: unknown control command accepted"; exit 1; } || true
grep -q "unknown command 'fly'" ctl_bad.json || { echo "FAIL: no error reply"; cat ctl_bad.json; exit 1; }
"$bin/stagecap" ctl --timeout-ms $ctl_ms --endpoint "tcp://127.0.0.1:$ctl" status > ctl_status.json
grep -q '"ok": true' ctl_status.json || { echo "FAIL: status"; cat ctl_status.json; exit 1; }
wait $sub_pid || { echo "FAIL: stagecap sub"; cat sub.log; exit 1; }
wait $py_pid || { echo "FAIL: python subscriber"; cat py.log; exit 1; }
"$bin/stagecap" ctl --timeout-ms $ctl_ms --endpoint "tcp://127.0.0.1:$ctl" shutdown > ctl_shutdown.json
wait $d_pid || { echo "FAIL: stagecapd exited with $?"; cat daemon.log; exit 1; }
cat sub.log
tail -2 daemon.log

got=$(wc -l < streamed.jsonl)
[ "$got" -eq "$frames" ] || { echo "FAIL: $got frames streamed, session has $frames"; exit 1; }
grep -q "sub: $frames frames (0 searching)" sub.log || { echo "FAIL: sub summary"; exit 1; }
grep -q "published $frames, dropped 0" daemon.log || { echo "FAIL: daemon accounting"; exit 1; }
/usr/bin/python3 - "$frames" <<'PY'
import json, sys
s = json.load(open("py.json"))
n = int(sys.argv[1])
assert s["frames"] == n, s
assert s["tracked"] == n, s
assert s["joints_per_frame"] == [19], s
assert s["first_frame"] == 0 and s["last_frame"] == n - 1, s
print("python subscriber:", s["frames"], "frames,", s["skeleton_joints"], "skeleton joints")
PY
bvh_frames=$(awk '/^Frames:/ {print $2}' streamed.bvh)
[ "$bvh_frames" -eq "$frames" ] || { echo "FAIL: BVH has $bvh_frames frames"; exit 1; }

# stagecapd smooths its output by default (smoothing:); so does track --smooth.
"$bin/stagecap" track --session "$session" --method "$method" --smooth --out offline.jsonl > track.log 2>&1
"$bin/stagecap" eval --session "$session" --compare offline.jsonl streamed.jsonl | tee eval.txt
"$bin/stagecap" eval --session "$session" --poses offline.jsonl --json offline.json > /dev/null
"$bin/stagecap" eval --session "$session" --poses streamed.jsonl --json streamed.json > /dev/null
/usr/bin/python3 - <<'PY'
import json
a = json.load(open("offline.json"))["joints"]
b = json.load(open("streamed.json"))["joints"]
for k in ("LW", "RW", "LA", "RA", "N", "ALL"):
    d = abs(a[k]["mean_cm"] - b[k]["mean_cm"])
    assert d < 0.5, f"{k}: offline {a[k]['mean_cm']:.2f} cm vs streamed {b[k]['mean_cm']:.2f} cm"
print("streamed = offline within 0.5 cm on every joint group")
PY
echo "service e2e: PASSED"
