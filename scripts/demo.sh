#!/usr/bin/env bash
# README command 1: set up a fresh Debian 12 machine, build, and run the demo
# on the bundled default (no cameras, no outside data):
#   1. stagecap demo: version, camera-model self-check, a simulated
#      stage_lights session (generated actor, CMU clip from Debian's
#      assimp-testmodels, coloured moving lights) into build/demo/stage_lights;
#   2. stagecapd replays it (config/replay-demo.yaml) and streams the skeleton
#      over ZeroMQ while `stagecap sub` prints the live stream and records it;
#   3. the accuracy table of what was streamed versus ground truth.
# Extra arguments go to `stagecap demo` (e.g. --frames 120).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
build_dir="${STAGECAP_BUILD_DIR:-$here/build}"
bin="$build_dir/bin"
out="$build_dir/demo"
"$bin/stagecap" demo --out "$out" "$@"
session="$out/stage_lights"
rm -f "$out/streamed.jsonl"

echo
echo "== stagecapd replaying $session; stagecap sub prints the live stream =="
echo "   (web monitor while it runs: http://127.0.0.1:8080/)"
"$bin/stagecap" sub --endpoint tcp://127.0.0.1:5555 --jsonl "$out/streamed.jsonl" \
  --bvh "$out/streamed.bvh" --idle-timeout 10 &
sub_pid=$!
trap 'kill $sub_pid 2>/dev/null || true' EXIT
sleep 0.5
"$bin/stagecapd" --config "$here/config/replay-demo.yaml" --replay "$session"
wait $sub_pid
trap - EXIT

echo
echo "== what was streamed vs ground truth (mean +- std cm, PCK AUC) =="
"$bin/stagecap" eval --session "$session" --poses "$out/streamed.jsonl" \
  --json "$out/streamed_eval.json" --plot "$out/streamed_pck.png"
echo "BVH of the stream: $out/streamed.bvh; PCK plot: $out/streamed_pck.png"
