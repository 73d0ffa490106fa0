#!/usr/bin/env bash
# Scale-out on loopback (docs/service.md "Scale-out"): three stagecapd
# processes, capture nodes "left" (cam_01, cam_02) and "right" (cam_03,
# cam_04) and a fusion node, replaying a simulated 4-view session:
#  1. consumer pacing (every frame through): the published poses equal a
#     single-process stagecapd's on the same session, max joint difference
#     < 1 mm;
#  2. recorded pacing at a quarter of the rate, looping, when_behind wait:
#     "right" is killed (SIGKILL) mid-stream and restarted: the fusion node
#     marks its cameras lost and keeps publishing from "left", no published
#     frame is skipped (the stream's frame numbers run on), "right" rejoins
#     (the time from its restart to its cameras streaming again is printed);
#  3. stagecap cameras --config lists the nodes; bad configs: a camera on two nodes, an unknown node, the fusion role
#     with a colour method: exit 1 with a message naming them.
#
#   scaleout_e2e.sh BIN_DIR WORK_DIR PORT_BASE
set -euo pipefail
bin="$1"; work="$2"; port="$3"
pub=$port; link=$((port + 1)); ctl=$((port + 2))
rm -rf "$work"; mkdir -p "$work"; cd "$work"
pids=()
trap 'for p in "${pids[@]}"; do kill -9 $p 2>/dev/null || true; done' EXIT

"$bin/stagecap" simulate --scenario stage_lights --frames 120 --out session > simulate.log 2>&1

config() {  # config PACING SPEED LOOP BEHIND [CONTROL]
  cat <<YAML
studio: {name: scaleout_e2e}
replay: {session: $work/session, pacing: $1, speed: $2, loop: $3}
pipeline: {method: full, detections: session, when_behind: $4, iterations: 15}
publish: {endpoint: 'tcp://127.0.0.1:$pub'}
control: {endpoint: '${5:-}'}
status_interval_s: 1
nodes:
  fusion: {endpoint: 'tcp://127.0.0.1:$link'}
  capture:
    - {name: left, cameras: [cam_01, cam_02]}
    - {name: right, cameras: [cam_03, cam_04]}
YAML
}

# 1. The same poses.
config consumer 1.0 false wait > consumer.yaml
"$bin/stagecap" sub --endpoint tcp://127.0.0.1:$pub --jsonl single.jsonl --idle-timeout 8 --quiet \
  > sub_single.log 2>&1 & s=$!; pids+=($s)
sleep 0.5
"$bin/stagecapd" --config consumer.yaml > single.log 2>&1
wait $s
"$bin/stagecap" sub --endpoint tcp://127.0.0.1:$pub --jsonl fused.jsonl --idle-timeout 8 --quiet \
  > sub_fused.log 2>&1 & s=$!; pids+=($s)
sleep 0.5
"$bin/stagecapd" --config consumer.yaml --role fusion > fusion.log 2>&1 & f=$!; pids+=($f)
"$bin/stagecapd" --config consumer.yaml --role capture --node left > left.log 2>&1 & l=$!; pids+=($l)
"$bin/stagecapd" --config consumer.yaml --role capture --node right > right.log 2>&1 & r=$!; pids+=($r)
wait $f || { echo "FAIL: the fusion node exited $?"; tail -5 fusion.log; exit 1; }
wait $l || { echo "FAIL: capture node left exited $?"; tail -5 left.log; exit 1; }
wait $r || { echo "FAIL: capture node right exited $?"; tail -5 right.log; exit 1; }
wait $s
/usr/bin/python3 - <<'PY' || { tail -3 fusion.log; exit 1; }
import json, sys
def load(p):
    return {j["frame"]: j["joints"] for j in map(json.loads, open(p))}
a, b = load("single.jsonl"), load("fused.jsonl")
if len(a) != 120 or set(a) != set(b):
    sys.exit(f"FAIL: single-process published {len(a)} frames, the fusion node {len(b)} (want 120 each)")
d = max(max(abs(x - y) for x, y in zip(a[f][k], b[f][k])) for f in a for k in a[f])
print(f"scale-out: 120 frames, max joint difference to single-process {d * 1000:.4f} mm")
if d >= 1e-3:
    sys.exit("FAIL: the fusion node's poses differ from single-process by 1 mm or more")
PY
grep "node left:" fusion.log | tail -1

# 2. A capture node killed and restarted.
config recorded 0.25 true wait tcp://127.0.0.1:$ctl > live.yaml
"$bin/stagecap" sub --endpoint tcp://127.0.0.1:$pub --jsonl live.jsonl --idle-timeout 20 --quiet \
  > sub_live.log 2>&1 & s=$!; pids+=($s)
"$bin/stagecapd" --config live.yaml --role fusion > lfusion.log 2>&1 & f=$!; pids+=($f)
"$bin/stagecapd" --config live.yaml --role capture --node left > lleft.log 2>&1 & l=$!; pids+=($l)
"$bin/stagecapd" --config live.yaml --role capture --node right > lright.log 2>&1 & r=$!; pids+=($r)
# Until the stream runs (both nodes' cameras), then 3 s more.
for _ in $(seq 300); do [ -s live.jsonl ] && break; sleep 0.1; done
[ -s live.jsonl ] || { echo "FAIL: no pose published"; tail -5 lfusion.log; exit 1; }
sleep 3
# The control socket's status shows every node.
"$bin/stagecap" ctl --endpoint tcp://127.0.0.1:$ctl status > ctl_status.json
/usr/bin/python3 - <<'PY'
import json, sys
s = json.load(open("ctl_status.json"))
s = s.get("status", s)
nodes = {n["name"]: n for n in s.get("nodes", [])}
if set(nodes) != {"left", "right"} or not all(n["connected"] for n in nodes.values()):
    sys.exit(f"FAIL: the control status shows nodes {nodes}")
print("scale-out: control status: role", s["role"], "; nodes",
      ", ".join(f'{k} ({v["frames"]} frames, clock offset {v["clock_offset_ms"]:.3f} ms)'
                for k, v in sorted(nodes.items())))
PY
kill -9 $r; wait $r 2>/dev/null || true
echo "killed right at $(date +%H:%M:%S.%3N)"
sleep 3
restart=$(date +%H:%M:%S.%3N)
"$bin/stagecapd" --config live.yaml --role capture --node right > lright2.log 2>&1 & r=$!; pids+=($r)
echo "restarted right at $restart"
for _ in $(seq 200); do
  grep -q "camera 'cam_03': streaming again" lfusion.log && grep -q "camera 'cam_04': streaming again" lfusion.log && break
  sleep 0.1
done
sleep 3
kill -TERM $l $r; wait $l || true; wait $r || true
kill -TERM $f; wait $f || { echo "FAIL: the fusion node exited $?"; exit 1; }
kill $s 2>/dev/null || true
grep -q "camera 'cam_03': lost" lfusion.log || { echo "FAIL: cam_03 was not marked lost"; exit 1; }
grep -q "capture node 'right' rejoined" lfusion.log || { echo "FAIL: right did not rejoin"; exit 1; }
grep -q "camera 'cam_03': streaming again" lfusion.log || { echo "FAIL: cam_03 did not stream again"; exit 1; }
/usr/bin/python3 - "$restart" <<'PY'
import json, re, sys
def t(s):
    h, m, x = s.split(":")
    return int(h) * 3600 + int(m) * 60 + float(x)
restart = t(sys.argv[1])
log = open("lfusion.log").read().splitlines()
again = [t(re.match(r"\[([\d:.]+)\]", l).group(1)) for l in log
         if "'cam_03': streaming again" in l or "'cam_04': streaming again" in l]
rejoined = [t(re.match(r"\[([\d:.]+)\]", l).group(1)) for l in log if "'right' rejoined" in l]
after = [x for x in again if x > restart]
if not after or not rejoined:
    sys.exit("FAIL: right's cameras did not stream again after its restart")
print(f"scale-out: right accepted again {rejoined[0] - restart:.2f} s and streaming again "
      f"{max(after[:2]) - restart:.2f} s after its restart")
frames = [json.loads(l)["frame"] for l in open("live.jsonl")]
skips = [(a, b) for a, b in zip(frames, frames[1:]) if b != (a + 1) % 120]
print(f"scale-out: {len(frames)} frames published while a node was killed and restarted, "
      f"{len(skips)} skipped")
if skips:
    sys.exit(f"FAIL: published frames skipped: {skips[:5]}")
PY
grep "status:" lfusion.log | tail -1 | cut -c1-160
grep "node right:" lfusion.log | tail -1

# stagecap cameras --config lists the nodes; --node checks one node's cameras.
"$bin/stagecap" cameras --config consumer.yaml --node right > cameras.log 2>&1
grep -q "capture node left *cam_01, cam_02" cameras.log || { echo "FAIL: cameras --config lists no nodes"; cat cameras.log; exit 1; }
grep -q "cam_03 *ok" cameras.log && ! grep -q "cam_01 *ok" cameras.log || { echo "FAIL: cameras --node right"; cat cameras.log; exit 1; }
echo "scale-out: stagecap cameras --config lists the nodes, --node right checks cam_03 and cam_04"

# 3. Bad configs name what is wrong.
bad() {  # bad NAME EXPECTED ARGS...
  local name="$1" expected="$2"; shift 2
  if "$bin/stagecapd" "$@" > "bad_$name.log" 2>&1; then echo "FAIL: $name: exit 0"; exit 1; fi
  grep -q "$expected" "bad_$name.log" || { echo "FAIL: $name: no '$expected'"; cat "bad_$name.log"; exit 1; }
  echo "scale-out: $name refused: $(grep -o "$expected.*" "bad_$name.log" | head -1)"
}
sed 's/cameras: \[cam_03, cam_04\]/cameras: [cam_03, cam_04, cam_01]/' consumer.yaml > twice.yaml
bad twice "camera 'cam_01' is already on node 'left'" --config twice.yaml --role fusion
bad unknown "no capture node 'zed'" --config consumer.yaml --role capture --node zed
sed 's/method: full/method: bt_det/' consumer.yaml > bt.yaml
bad method "role fusion runs the full method only" --config bt.yaml --role fusion
echo "scaleout e2e: PASSED"
