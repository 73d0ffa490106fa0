#!/usr/bin/env bash
# The web monitor in a real browser: stagecapd replays the test session in a
# loop with `monitor:` on, and headless Chromium (Debian's chromium and
# chromium-driver, driven by python3-selenium) loads the page;
# tests/monitor_browser_check.py checks it and the recording it starts opens.
#
#   monitor_browser_e2e.sh BIN_DIR SESSION WORK_DIR SOURCE_DIR [PORT_BASE]
set -euo pipefail
bin="$1"; session="$2"; work="$3"; src="$4"; port="${5:-28055}"
http=$((port + 1))
for tool in chromium chromedriver; do
  command -v $tool >/dev/null || { echo "SKIPPED: $tool is not installed (scripts/setup.sh --with-test-tools)"; exit 0; }
done
/usr/bin/python3 -c "import selenium" 2>/dev/null || { echo "SKIPPED: python3-selenium is not installed (scripts/setup.sh --with-test-tools)"; exit 0; }
rm -rf "$work"; mkdir -p "$work/home"; cd "$work"
export HOME="$work/home"  # Chromium's profile and caches stay here
cams=$(grep -c "^  - name:" "$session/session.yaml")
cat > daemon.yaml <<YAML
studio: {name: monitor_browser}
replay: {session: $session, pacing: recorded, loop: true}
pipeline: {method: full, detections: session, when_behind: drop}
publish: {endpoint: 'tcp://127.0.0.1:$port'}
control: {endpoint: ''}
monitor: {listen: '127.0.0.1:$http', recordings_dir: $work/recordings}
exit_at_end: false
YAML
"$bin/stagecapd" --config daemon.yaml > daemon.log 2>&1 & d=$!
trap 'kill $d 2>/dev/null || true' EXIT
# Until the monitor answers (the daemon preloads the replay and warms the
# tracker up first; a loaded machine takes longer), at most 20 s x the scale.
/usr/bin/python3 - "http://127.0.0.1:$http/" "${STAGECAP_TEST_TIME_SCALE:-1}" <<'PY' || {
import sys, time, urllib.request
url, scale = sys.argv[1], float(sys.argv[2])
t0 = time.time()
while time.time() - t0 < 20 * scale:
    try:
        urllib.request.urlopen(url, timeout=2).read()
        sys.exit(0)
    except Exception:
        time.sleep(0.2)
sys.exit(1)
PY
  echo "FAIL: the monitor did not answer on port $http"; tail -5 daemon.log; exit 1; }
/usr/bin/python3 "$src/tests/monitor_browser_check.py" --url "http://127.0.0.1:$http/" \
  --stream "tcp://127.0.0.1:$port" --proto "$src/proto/stagecap.proto" \
  --screenshot "$work/monitor.png" --cameras "$cams" | tee check.log || {
  echo "FAIL: browser check"; tail -5 daemon.log; exit 1; }
grep -q "monitor browser check: OK" check.log || exit 1
dir=$(awk '/^RECORDED_DIR / {print $2}' check.log)
[ -f "$dir/session.yaml" ] || { echo "FAIL: no session at '$dir'"; exit 1; }
"$bin/bench_session" "$dir" | tee session.log
grep -q "framesets" session.log || { echo "FAIL: the recorded session does not open"; exit 1; }
kill -TERM $d; wait $d || true
echo "monitor browser e2e: PASSED"
