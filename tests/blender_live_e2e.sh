#!/usr/bin/env bash
# The Blender live add-on (tools/blender/stagecap_live.py) inside Blender's
# own event loop (a window on a virtual X display: Blender runs timers only
# in its event loop, which -b does not run), against stagecapd replaying the
# test session in a loop; tests/blender_live_check.py measures.
#
#   blender_live_e2e.sh BIN_DIR SESSION WORK_DIR SOURCE_DIR [PORT]
#
# Run 1: the armature's evaluated bone heads equal the applied frames'
# joints (< 1 cm), frames keep arriving while the loop runs, and stagecapd
# is restarted with another actor (a longer forearm) once Blender has been
# driven for 2 s: the add-on
# reconnects, reads the header again and rebuilds the armature.
# Run 2 (4 s): record-to-action keyframes what arrives.
# STAGECAP_TEST_TIME_SCALE (an integer, default 1; scripts/test.sh sets it
# for sanitizer builds, whose daemon tracks several times slower) stretches
# the windows in which frames must arrive.
set -euo pipefail
scale="${STAGECAP_TEST_TIME_SCALE:-1}"
bin="$1"; session="$2"; work="$3"; src="$4"; port="${5:-27755}"
command -v blender >/dev/null || { echo "SKIPPED: blender is not installed (scripts/setup.sh --with-test-tools)"; exit 0; }
command -v xvfb-run >/dev/null || { echo "SKIPPED: xvfb-run (Debian xvfb) is not installed: Blender runs timers only in its event loop, which needs a display (scripts/setup.sh --with-test-tools)"; exit 0; }
rm -rf "$work"; mkdir -p "$work/home" "$work/tmp"; cd "$work"
# Blender writes its session recovery and any user files here, not in the system's.
export HOME="$work/home" TMPDIR="$work/tmp"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
# Another actor: the session's with the left forearm 3 cm longer.
cp -r "$session/actor" other_actor
python3 - other_actor/actor.yaml <<'PY'
import re, sys
p = sys.argv[1]
s = open(p).read()
s2 = re.sub(r"(- name: l_wrist\n\s+parent: l_elbow\n\s+offset: \[)(-?[0-9.]+)",
            lambda m: m.group(1) + str(float(m.group(2)) - 0.03), s, count=1)
assert s2 != s, "l_wrist offset not found"
open(p, "w").write(s2)
PY
config() {  # $1: extra line
  cat <<YAML
studio: {name: blender_live}
replay: {session: $session, pacing: recorded, loop: true}
pipeline: {method: full, detections: session, when_behind: drop}
publish: {endpoint: 'tcp://127.0.0.1:$port'}
control: {endpoint: ''}
exit_at_end: false
$1
YAML
}
config "" > first.yaml
config "actor: $work/other_actor/actor.yaml" > second.yaml

blender_run() {  # $1 result, $2 seconds, $3 extra
  timeout $((120 * scale)) xvfb-run -a -s "-screen 0 1024x768x24" blender --factory-startup \
    --python "$src/tests/blender_live_check.py" -- "tcp://127.0.0.1:$port" "$1" "$2" ${3:-} \
    > "$1.log" 2>&1
}

wait_for() {  # $1 pattern in live.json.log, $2 seconds
  for _ in $(seq $(( $2 * 10 ))); do
    grep -q "$1" live.json.log 2>/dev/null && return 0
    sleep 0.1
  done
  echo "FAIL: no '$1' from Blender in $2 s"; cat live.json.log; exit 1
}
"$bin/stagecapd" --config first.yaml > daemon1.log 2>&1 & d1=$!; pids+=($d1)
blender_run live.json $((90 * scale)) & b=$!
# Blender takes 2 s to start here, longer on a loaded machine: wait for the
# armature, let it be driven, restart stagecapd, wait for the rebuild, let
# it be driven again, then tell the check to finish.
wait_for "from the stream header" $((60 * scale))
sleep $((2 * scale))
kill -TERM $d1; wait $d1 || true
"$bin/stagecapd" --config second.yaml > daemon2.log 2>&1 & d2=$!; pids+=($d2)
wait_for "armature .* rebuilt" $((30 * scale))
sleep $((2 * scale))
touch live.json.stop
wait $b || { echo "FAIL: blender"; cat live.json.log; exit 1; }
grep "stagecap live:" live.json.log || true
/usr/bin/python3 - live.json "$scale" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
scale = int(sys.argv[2])
s = r["samples"]
print(f"blender live: {r['frames_applied']} frames applied of {r['frames_received']} received; "
      f"{r['checked_frames']} checked, bone heads within {r['max_head_error_m'] * 1000:.4f} mm "
      f"(worst {r['worst_bone']}); {r['restarts']} restart(s), {r['rebuilds']} rebuild(s); "
      f"{len(s)} samples of the applied count: {[n for _, n in s]}")
assert not r["background"], "ran without Blender's event loop"
assert r["checked_frames"] >= 5, r
assert r["max_head_error_m"] < 0.01, r
assert r["restarts"] >= 1 and r["rebuilds"] >= 1, r["messages"]
rises = sum(1 for a, b in zip(s, s[1:]) if b[1] > a[1])
assert rises >= 5, f"frames did not keep arriving while the loop ran: {s}"
late = [n for t, n in s if t > s[-1][0] - 1.9 * scale]
assert late and late[-1] > late[0], f"no frames after the restart: {s}"
PY
kill -TERM $d2; wait $d2 || true

"$bin/stagecapd" --config first.yaml > daemon3.log 2>&1 & d3=$!; pids+=($d3)
blender_run record.json $((4 * scale)) --record || { echo "FAIL: blender (record)"; cat record.json.log; exit 1; }
kill -TERM $d3; wait $d3 || true
/usr/bin/python3 - record.json "$scale" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
a = r.get("action")
print(f"blender record: action {a}")
# Keys by the stream's frame number (the 30-frame replay loops, so a frame
# number seen twice is keyed once): at least 10 in 4 s, 5 when a sanitizer
# build's daemon sends a few frames a second.
need = 10 if int(sys.argv[2]) == 1 else 5
assert a and a["fcurves"] > 0 and need <= a["keyframes"] <= r["frames_applied"], r
PY
echo "blender live e2e: PASSED"
