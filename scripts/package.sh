#!/usr/bin/env bash
# Builds the Debian package of this tree: scripts/setup.sh (Debian packages,
# configure, build), then CPack's DEB generator (cmake/stagecap_install.cmake)
# into build/package/, then its listing and lintian's verdict when lintian
# is installed (scripts/setup.sh --with-test-tools).
#
#   scripts/package.sh [setup.sh options, e.g. --no-install]
#   sudo apt install ./build/package/stagecap_0.1.0-1_amd64.deb
#
# STAGECAP_BUILD_DIR as for setup.sh.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${STAGECAP_BUILD_DIR:-$here/build}"
"$here/scripts/setup.sh" "$@"
out="$build_dir/package"
rm -f "$out"/stagecap_*.deb
cpack --config "$build_dir/CPackConfig.cmake" -B "$out"
deb="$(ls "$out"/stagecap_*.deb)"
echo
dpkg-deb -f "$deb"
contents="$(dpkg-deb -c "$deb")"
if ! grep -q 'models/mediapipe_pose/.*\.onnx' <<< "$contents"; then
  echo "NOTE: the build has no BlazePose models (npm could not fetch them): the package"
  echo "      works with detections: session|external|none, not blazepose"
fi
if command -v lintian >/dev/null; then
  verdict="$(lintian "$deb" 2>&1 | grep -v "running with root privileges" || true)"
  echo "lintian: ${verdict:-no errors, no warnings}"
fi
echo "package: $deb"
