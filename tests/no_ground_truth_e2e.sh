#!/usr/bin/env bash
# Every command that takes a session, on a session without ground truth (a
# recording of real footage, e.g. a Pose2Sim import, has no gt/): the
# simulated test session with gt/ removed, then also without detections/.
#
#   no_ground_truth_e2e.sh BIN_DIR SESSION WORK_DIR [MODEL_DIR]
#
# detect runs only where the BlazePose models are (MODEL_DIR); the others
# always. Each command must succeed and produce its output; eval, which
# needs ground truth, must say so and exit 1.
set -euo pipefail
bin="$1"; fixture="$2"; work="$3"; models="${4:-}"
rm -rf "$work"; mkdir -p "$work"; cd "$work"
cp -r "$fixture" real
rm -rf real/gt
sed -i 's/^ground_truth: true/ground_truth: false/' real/session.yaml
fail() { echo "FAILED: $*" >&2; exit 1; }
run() {  # name, command...: must exit 0
  local name="$1"; shift
  if ! "$@" > "$name.log" 2>&1; then cat "$name.log" >&2; fail "$name: exit code $?"; fi
  echo "ok: $name"
}

run track "$bin/stagecap" track --session real --out poses.jsonl
[[ $(wc -l < poses.jsonl) -eq 30 ]] || fail "track: $(wc -l < poses.jsonl) pose lines, expected 30"
run track_smooth "$bin/stagecap" track --session real --method bt_det --smooth --out smoothed.jsonl
run segment "$bin/stagecap" segment --session real --poses poses.jsonl --out seg
[[ -n $(find seg -name '*.png' | head -1) ]] || fail "segment wrote no label maps"
run calibrate_report "$bin/stagecap" calibrate report --calib real/calibration.toml --session real
grep -q "overall median" calibrate_report.log || fail "calibrate report printed no median"
run calibrate_person "$bin/stagecap" calibrate extrinsics --method person --session real \
  --height 1.7 --out person.toml
[[ -s person.toml ]] || fail "calibrate extrinsics wrote no calibration"
run export_bvh "$bin/stagecap" export-bvh --poses poses.jsonl --actor real/actor/actor.yaml \
  --out poses.bvh
grep -q "^Frames: 30" poses.bvh || fail "export-bvh: not 30 frames"

# eval needs ground truth: a clear error, exit 1.
set +e
"$bin/stagecap" eval --session real --compare poses.jsonl > eval.log 2>&1
code=$?
set -e
[[ $code -eq 1 ]] || fail "eval without gt/: exit $code, expected 1"
grep -q "real: no gt/joints3d.jsonl" eval.log || fail "eval: $(cat eval.log)"
echo "ok: eval says the session has no ground truth"

if [[ -n "$models" && -f "$models/pose_landmark_lite.onnx" ]]; then
  run detect "$bin/stagecap" detect --session real --model lite --frames 5 --out det
  grep -q "person found in" detect.log || fail "detect printed no summary"
  # No detections/ either (raw footage): detect, then track on what it found.
  cp -r real raw
  rm -rf raw/detections
  sed -i 's/^detections: true/detections: false/' raw/session.yaml
  run detect_raw "$bin/stagecap" detect --session raw --model lite --frames 5 --out det_raw
  [[ $(cat det_raw/detections/*.jsonl | wc -l) -eq 15 ]] || fail "detect: not 5 frames x 3 views"
  run track_raw "$bin/stagecap" track --session raw --detections det_raw --frames 5 --out raw.jsonl
else
  echo "note: BlazePose models absent ($models): detect not run"
fi
echo "PASSED"
