#!/usr/bin/env bash
# Scale-out figures (docs/service.md "Scale-out"): one session replayed at its
# recorded rate (preloaded, as the demo: a replay then costs what a camera
# does) by one stagecapd, then by two capture nodes (2 views each) and a
# fusion node on this machine's loopback. Prints per run the poses published
# and dropped and the capture-to-publish latency, and for the nodes the bytes
# per view and frame and per second in each direction.
#
#   scripts/bench_scaleout.sh [SESSION]     (default: a simulated stage_lights,
#                                            4 VGA views, 300 frames at 30 fps)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${STAGECAP_BUILD_DIR:-$here/build}/bin"
work="${STAGECAP_BUILD_DIR:-$here/build}/bench_scaleout"
mkdir -p "$work"; cd "$work"
session="${1:-$work/session}"
if [ ! -f "$session/session.yaml" ]; then
  "$bin/stagecap" simulate --scenario stage_lights --out "$session" > simulate.log
fi
cams=$(grep "^  - name:" "$session/session.yaml" | awk '{print $3}')
read -r -a names <<< "$(echo $cams)"
[ "${#names[@]}" -eq 4 ] || { echo "bench_scaleout: needs a 4-view session"; exit 2; }
cat > studio.yaml <<YAML
studio: {name: bench_scaleout}
replay: {session: $session, pacing: recorded, preload: true}
pipeline: {method: full, detections: session, when_behind: drop, iterations: 15}
publish: {endpoint: 'tcp://127.0.0.1:28200'}
smoothing: {enabled: true, lag_frames: 0}
control: {endpoint: ''}
status_interval_s: 60
nodes:
  fusion: {endpoint: 'tcp://127.0.0.1:28201'}
  capture:
    - {name: a, cameras: [${names[0]}, ${names[1]}]}
    - {name: b, cameras: [${names[2]}, ${names[3]}]}
YAML
echo "== single process"
"$bin/stagecapd" --config studio.yaml > single.log 2>&1
grep "status:" single.log | tail -1 | sed 's/; stage ms.*//; s/.*status: //'
echo "== 2 capture nodes + fusion node (loopback)"
"$bin/stagecapd" --config studio.yaml --role fusion > fusion.log 2>&1 & f=$!
"$bin/stagecapd" --config studio.yaml --role capture --node a > a.log 2>&1 & a=$!
"$bin/stagecapd" --config studio.yaml --role capture --node b > b.log 2>&1 & b=$!
wait $f; wait $a; wait $b
grep "status:" fusion.log | tail -1 | sed 's/; stage ms.*//; s/.*status: //'
fps=$(grep "^fps:" "$session/session.yaml" | awk '{print $2}')
grep -E "\] node [ab]:" fusion.log | tail -2 | /usr/bin/python3 -c '
import re, sys
fps = float(sys.argv[1])
for line in sys.stdin:
    m = re.search(r"node (\w+): \w+, (\d+) frames \((\d+) B each\), (\d+) segments \((\d+) B each.*?([\d.]+) MB to it", line)
    if not m:
        continue
    node, frames, fb, segs, sb, mb = m.group(1), int(m.group(2)), int(m.group(3)), int(m.group(4)), int(m.group(5)), float(m.group(6))
    views = 2
    framesets = frames / views
    up = fb + sb * segs / frames            # node -> fusion, per view and frame
    down = mb * 1e6 / framesets / views     # fusion -> node, per view and frame
    print(f"node {node}: per view and frame {up:.0f} B to the fusion node ({fb} B frame + "
          f"{segs / frames:.2f} x {sb} B segmentation), {down:.0f} B from it; "
          f"at {fps:.0f} fps {up * fps / 1e3:.1f} kB/s up, {down * fps / 1e3:.1f} kB/s down per view")
' "$fps"
