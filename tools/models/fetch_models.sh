#!/usr/bin/env bash
# Fetches @mediapipe/pose with the machine's npm, verifies its checksum, and
# converts the BlazePose models to ONNX (tflite_to_onnx.py) with reference
# outputs for the conversion test (make_reference.py). Run by the build
# (libs/detection/CMakeLists.txt, target detection_models) or by hand:
#
#   tools/models/fetch_models.sh OUT_DIR
#
# OUT_DIR gets pose_landmark_{lite,full,heavy}.onnx, pose_detection.onnx,
# *.ref and a stamp file; the tarball is cached in OUT_DIR/npm. Idempotent.
# When npm cannot reach its registry this prints "SKIPPED: ..." and exits 0:
# the build goes on and the tests that need the models skip. A checksum
# mismatch is an error (exit 1).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
out="${1:?usage: fetch_models.sh OUT_DIR}"
python="${STAGECAP_PYTHON:-/usr/bin/python3}"
lock="$here/mediapipe_pose.lock"
get() { sed -n "s/^$1=//p" "$lock"; }
package="$(get package)@$(get version)"
tarball="$(get tarball)"
want_sha="$(get sha256)"
stamp="$out/stamp"
converter=("$here"/tflite_reader.py "$here"/tflite_to_onnx.py "$here"/tflite_reference.py
           "$here"/make_reference.py)
stamp_text="$package $want_sha $(cat "${converter[@]}" | sha256sum | cut -c1-16)"

if [[ -f "$stamp" && "$(cat "$stamp")" == "$stamp_text" ]]; then
  exit 0
fi
mkdir -p "$out/npm"
if [[ ! -f "$out/npm/$tarball" ]]; then
  echo "fetch_models: npm pack $package"
  if ! (cd "$out/npm" && npm pack "$package" --silent --fetch-retries=1 \
          --fetch-timeout=60000 >/dev/null 2>"$out/npm/pack.log"); then
    echo "fetch_models: SKIPPED: npm pack $package failed (registry unreachable?);" \
         "BlazePose tests will skip. See $out/npm/pack.log" >&2
    rm -f "$out/npm/$tarball"
    exit 0
  fi
fi
have_sha="$(sha256sum "$out/npm/$tarball" | cut -d' ' -f1)"
if [[ "$have_sha" != "$want_sha" ]]; then
  echo "fetch_models: $out/npm/$tarball: sha256 $have_sha, expected $want_sha" \
       "($lock); refusing to use it" >&2
  rm -f "$out/npm/$tarball"
  exit 1
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
tar -xzf "$out/npm/$tarball" -C "$tmp" package/pose_landmark_lite.tflite \
  package/pose_landmark_full.tflite package/pose_landmark_heavy.tflite \
  package/pose_solution_packed_assets.data
# The packed assets file is the person detector's TFLite flatbuffer
# (pose_solution_packed_assets_loader.js: pose_detection.tflite, bytes 0..end).
mv "$tmp/package/pose_solution_packed_assets.data" "$tmp/package/pose_detection.tflite"
for m in pose_landmark_lite pose_landmark_full pose_landmark_heavy pose_detection; do
  range=0,1
  [[ $m == pose_detection ]] && range=-1,1
  "$python" "$here/tflite_to_onnx.py" "$tmp/package/$m.tflite" "$out/$m.onnx.tmp"
  mv "$out/$m.onnx.tmp" "$out/$m.onnx"
  "$python" "$here/make_reference.py" "$tmp/package/$m.tflite" "$out/$m.ref" --range=$range
done
echo "$stamp_text" >"$stamp"
echo "fetch_models: models in $out"
