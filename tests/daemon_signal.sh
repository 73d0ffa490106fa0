#!/usr/bin/env bash
# stagecapd on live (Aravis Fake) cameras stops cleanly on SIGTERM: it
# finishes the framesets in flight, logs the final status and exits 0.
#   daemon_signal.sh BIN_DIR WORK_DIR PORT
set -euo pipefail
bin="$1"; work="$2"; port="${3:-25855}"
rm -rf "$work"; mkdir -p "$work"; cd "$work"
cat > daemon.yaml <<YAML
studio: {name: signal}
sync: {policy: timestamp, fps: 30}
defaults: {format: Mono8, width: 640, height: 480, fps: 30, buffers: 16}
cameras:
  - {name: cam_01, backend: aravis, id: Fake_1}
  - {name: cam_02, backend: aravis, id: Fake_1}
pipeline: {method: full, detections: none}
publish: {endpoint: 'tcp://127.0.0.1:$port'}
control: {endpoint: 'tcp://127.0.0.1:$((port + 1))'}
status_interval_s: 1
YAML
"$bin/stagecapd" --config daemon.yaml > daemon.log 2>&1 &
pid=$!
sleep 3
kill -TERM $pid
code=0; wait $pid || code=$?
cat daemon.log | tail -4
[ "$code" -eq 0 ] || { echo "FAIL: exit code $code after SIGTERM"; exit 1; }
grep -q "stopping: finishing" daemon.log || { echo "FAIL: no orderly stop"; exit 1; }
grep -q "exit 0" daemon.log || { echo "FAIL: no exit line"; exit 1; }
echo "daemon signal: PASSED"
