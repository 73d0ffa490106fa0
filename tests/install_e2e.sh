#!/usr/bin/env bash
# Installed stagecap, run with the build and source trees out of the way.
#
#   install_e2e.sh prefix BUILD_DIR SOURCE_DIR [PORT]   cmake --install into a temporary prefix
#   install_e2e.sh deb    BUILD_DIR SOURCE_DIR [PORT]   cpack -G DEB, check the .deb
#                                                       (dpkg-deb -c / -I, lintian), dpkg-deb -x
#
# Then, in a mount namespace where BUILD_DIR and SOURCE_DIR are empty
# (unshare -m: nothing outside the namespace changes), the installed
# binaries: `stagecap version` (the package version), `stagecap demo` (the
# camera self-check and a short simulated session) + track + eval,
# stagecapd replaying it with the shipped replay-demo.yaml
# found by name while `stagecap sub` and the installed Python subscriber
# receive every frame, BlazePose from the installed models (when the build
# has them), and the installed /etc config refused for its missing
# calibration (exit 1, naming the file). Everything lives in a temporary
# folder under $TMPDIR, removed at the end.
set -euo pipefail
mode="$1"; build="$(cd "$2" && pwd)"; src="$(cd "$3" && pwd)"; port="${4:-26055}"
work="$(mktemp -d "${TMPDIR:-/tmp}/stagecap_install_${mode}.XXXXXX")"
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

case "$mode" in
  prefix)
    env -u DESTDIR cmake --install "$build" --prefix "$work/prefix" > "$work/install.log" ||
      { cat "$work/install.log"; fail "cmake --install"; }
    root="$work/prefix"; usr="$root"; etc="$root/etc/stagecap"
    unit="$root/lib/systemd/system/stagecapd.service"
    want_exec="ExecStart=$usr/bin/stagecapd --config $etc/stagecapd.yaml"
    etc_error="$etc/studio.toml: cannot open calibration file"
    ;;
  deb)
    env -u DESTDIR cpack --config "$build/CPackConfig.cmake" -B "$work/pkg" > "$work/cpack.log" 2>&1 ||
      { cat "$work/cpack.log"; fail "cpack"; }
    deb="$(ls "$work"/pkg/stagecap_*.deb)"
    echo "package: $(basename "$deb") ($(du -h "$deb" | cut -f1))"
    dpkg-deb -c "$deb" | awk '{print $6}' > "$work/contents"
    for f in ./usr/bin/stagecap ./usr/bin/stagecapd ./etc/stagecap/stagecapd.yaml \
             ./lib/systemd/system/stagecapd.service ./usr/share/stagecap/proto/stagecap.proto \
             ./usr/share/stagecap/config/replay-demo.yaml ./usr/share/stagecap/python/stagecap_subscribe.py \
             ./usr/share/stagecap/blender/stagecap_live.py \
             ./usr/share/doc/stagecap/copyright ./usr/share/doc/stagecap/changelog.Debian.gz \
             ./usr/share/man/man1/stagecap.1.gz ./usr/share/man/man8/stagecapd.8.gz; do
      grep -qx "$f" "$work/contents" || fail "$f is not in the package"
    done
    version="$(dpkg-deb -f "$deb" Version)"
    depends="$(dpkg-deb -f "$deb" Depends)"
    echo "Version: $version"
    echo "Depends: $depends"
    for lib in libopencv-core libtbb libzmq5 libprotobuf libaravis adduser; do
      [[ "$depends" == *"$lib"* ]] || fail "Depends lacks $lib (shlibdeps)"
    done
    dpkg-deb -e "$deb" "$work/control"
    grep -qx /etc/stagecap/stagecapd.yaml "$work/control/conffiles" || fail "conffiles"
    for s in postinst prerm postrm; do
      sh -n "$work/control/$s" || fail "$s: shell syntax"
      [[ "$(stat -c %a "$work/control/$s")" == 755 ]] || fail "$s is not 0755"
    done
    if command -v lintian >/dev/null; then
      lintian "$deb" > "$work/lintian.txt" 2>&1 || true
      echo "lintian: $(grep -c '^E:' "$work/lintian.txt" || true) errors," \
           "$(grep -c '^W:' "$work/lintian.txt" || true) warnings"
      sed 's/^/  /' "$work/lintian.txt" | grep -v "root privileges" || true
      ! grep -q '^E:' "$work/lintian.txt" || fail "lintian reports errors"
    else
      echo "NOTE: lintian is not installed (scripts/setup.sh --with-test-tools); not run"
    fi
    dpkg-deb -x "$deb" "$work/root"
    bash "$src/tests/deb_maintainer_scripts.sh" "$work/control" \
      "$work/root/lib/systemd/system/stagecapd.service" "$work/maintainer" > "$work/mst.log" 2>&1 ||
      { cat "$work/mst.log"; fail "maintainer scripts"; }
    # (Their SKIPPED is a note here: the rest of this test still runs.)
    sed 's/^SKIPPED:/NOTE: maintainer scripts not run:/' "$work/mst.log"
    root="$work/root"; usr="$root/usr"; etc="$root/etc/stagecap"
    unit="$root/lib/systemd/system/stagecapd.service"
    want_exec="ExecStart=/usr/bin/stagecapd --config /etc/stagecap/stagecapd.yaml"
    # The extracted /etc config names the package's /usr paths, which this
    # machine does not have: its first error is the offsets file, which the
    # package does contain.
    grep -qx ./usr/share/stagecap/config/detection/blazepose_full_offsets.yaml "$work/contents" ||
      fail "the offsets file the config names is not in the package"
    etc_error="detection_offsets: /usr/share/stagecap/config/detection/blazepose_full_offsets.yaml: cannot open"
    "$usr/bin/stagecap" version | head -1 | grep -qF "(package $version," ||
      fail "stagecap version does not report the package version $version"
    ;;
  *) echo "usage: install_e2e.sh prefix|deb BUILD_DIR SOURCE_DIR [PORT]" >&2; exit 2 ;;
esac

for f in "$usr/bin/stagecap" "$usr/bin/stagecapd" "$etc/stagecapd.yaml" "$unit" \
         "$usr/share/stagecap/proto/stagecap.proto" "$usr/share/doc/stagecap/README.md" \
         "$usr/share/stagecap/blender/stagecap_live.py"; do
  [[ -e "$f" ]] || fail "$f was not installed"
done
grep -qxF "$want_exec" "$unit" || { grep ExecStart "$unit" || true; fail "unit: expected $want_exec"; }
grep -q "^User=stagecap" "$unit" && grep -q "^ProtectSystem=strict" "$unit" || fail "unit not hardened"
if [[ "$mode" == prefix ]] && command -v systemd-analyze >/dev/null; then
  systemd-analyze verify "$unit" || fail "systemd-analyze verify $unit"
  systemd-analyze security --offline=yes "$unit" 2>/dev/null | tail -1 || true
fi
# The build's models must be installed; without them the BlazePose step is skipped.
if [[ "$mode" == prefix ]]; then
  # An install over an edited config keeps it and puts the new one beside it.
  echo "# edited by the studio" >> "$etc/stagecapd.yaml"
  env -u DESTDIR cmake --install "$build" --prefix "$work/prefix" > "$work/install2.log" ||
    { cat "$work/install2.log"; fail "second cmake --install"; }
  tail -1 "$etc/stagecapd.yaml" | grep -qx "# edited by the studio" || fail "re-install overwrote the config"
  [[ -f "$etc/stagecapd.yaml.new" ]] || fail "re-install did not leave stagecapd.yaml.new"
  echo "re-install: the edited stagecapd.yaml kept, the new example in stagecapd.yaml.new"
fi
models=0
if [[ -f "$build/models/mediapipe_pose/pose_landmark_lite.onnx" ]]; then
  [[ -f "$usr/share/stagecap/models/mediapipe_pose/pose_landmark_lite.onnx" ]] ||
    fail "the build has BlazePose models, the install has none"
  models=1
fi

# The run, from a copy of this script's second half outside the source tree.
cat > "$work/run.sh" <<'RUN'
set -euo pipefail
usr="$1"; etc="$2"; work="$3"; port="$4"; models="$5"; build="$6"; src="$7"; hide="$8"
etc_error="$9"
fail() { echo "FAIL: $*"; exit 1; }
# Only the installed lookups: no override from the caller's environment.
unset STAGECAP_MODEL_DIR STAGECAP_CONFIG_DIR
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true' EXIT   # subscribers left by a failure
if [[ "$hide" == 1 ]]; then
  mount -t tmpfs stagecap_hidden "$build"
  mount -t tmpfs stagecap_hidden "$src"
  # (A build tree inside the source tree is gone with it.)
  [[ -z "$(ls -A "$src")" ]] && { [[ ! -e "$build" ]] || [[ -z "$(ls -A "$build")" ]]; } ||
    fail "the trees are not hidden"
  echo "build tree and source tree hidden: $build, $src are empty here"
fi
bin="$usr/bin"
cd "$work"
"$bin/stagecap" version | head -1
"$bin/stagecapd" --version
if [[ ! -f /usr/share/assimp/models/BVH/01_01.bvh ]]; then
  echo "SKIPPED: the run needs Debian's assimp-testmodels (the demo's clip)"; exit 0
fi
# The README's demo from the install: self-check and a short simulated session.
"$bin/stagecap" demo --frames 8 --out . > demo.log 2>&1 || { cat demo.log; fail "installed stagecap demo"; }
grep -q "self-check: PASSED" demo.log && [[ -f stage_lights/preview.png ]] ||
  { cat demo.log; fail "installed stagecap demo: no self-check or no session"; }
echo "stagecap demo: self-check PASSED, $(grep -m1 'simulated session' demo.log | sed 's/^ *//')"
mv stage_lights session
"$bin/stagecap" track --session session --method full --out track.jsonl > track.log 2>&1 ||
  { cat track.log; fail "installed stagecap track"; }
"$bin/stagecap" eval --session session --poses track.jsonl > eval.log 2>&1 ||
  { cat eval.log; fail "installed stagecap eval"; }
grep -m1 -E "^ *ALL" eval.log || { cat eval.log; fail "eval printed no ALL row"; }
# stagecapd with the shipped example, found by name (share/stagecap/config).
"$bin/stagecap" sub --endpoint "tcp://127.0.0.1:$port" --jsonl streamed.jsonl --idle-timeout 8 \
  --quiet > sub.log 2>&1 &
sub_pid=$!
pids+=($sub_pid)
py_pid=
if /usr/bin/python3 -c "import zmq, google.protobuf" 2>/dev/null && command -v protoc >/dev/null; then
  /usr/bin/python3 "$usr/share/stagecap/python/stagecap_subscribe.py" \
    --endpoint "tcp://127.0.0.1:$port" --idle-timeout 8 --json py.json > py.log 2>&1 &
  py_pid=$!
  pids+=($py_pid)
fi
sleep 1
# Consumer-paced (the example paces at the session's rate and drops when
# behind, as live): every frameset must arrive for the count below.
"$bin/stagecapd" --config replay-demo.yaml --replay session --pacing consumer \
  --publish "tcp://127.0.0.1:$port" --control "" --monitor "127.0.0.1:0" > daemon.log 2>&1 || { cat daemon.log; fail "installed stagecapd"; }
wait $sub_pid || { cat sub.log; fail "stagecap sub"; }
grep -q "published 8, dropped 0" daemon.log || { cat daemon.log; fail "daemon accounting"; }
grep -q "web monitor on http://127.0.0.1:" daemon.log || { cat daemon.log; fail "no web monitor"; }
[[ "$(wc -l < streamed.jsonl)" -eq 8 ]] || fail "$(wc -l < streamed.jsonl) frames streamed, expected 8"
echo "stagecapd --config replay-demo.yaml: published 8, dropped 0; stagecap sub got 8"
if [[ -n "$py_pid" ]]; then
  wait $py_pid || { cat py.log; fail "installed Python subscriber"; }
  /usr/bin/python3 -c "import json, sys; n = json.load(open('py.json'))['frames']
print('python subscriber (installed proto):', n, 'frames'); sys.exit(0 if n == 8 else 1)" ||
    fail "python subscriber frames"
fi
if [[ "$models" == 1 ]]; then
  "$bin/stagecap" detect --session session --out det --model lite --frames 2 > detect.log 2>&1 ||
    { cat detect.log; fail "installed stagecap detect (installed models)"; }
  grep -m1 "person found" detect.log || { cat detect.log; fail "detect found no person"; }
fi
# The installed daemon config: parsed, refused for the first file the studio
# provides (the calibration), or in an extracted package for the /usr path.
set +e
"$bin/stagecapd" --config "$etc/stagecapd.yaml" > etc.log 2>&1
code=$?
set -e
[[ $code -eq 1 ]] && grep -qF "$etc_error" etc.log ||
  { cat etc.log; fail "the /etc config: expected exit 1 and '$etc_error', got $code"; }
echo "stagecapd --config $etc/stagecapd.yaml: exit 1, $(tail -1 etc.log)"
RUN
if ! unshare --mount --map-root-user true 2>/dev/null; then
  # The point of the run is that the trees are gone: without a mount
  # namespace it proves nothing (the layout checks above did pass).
  echo "SKIPPED: unshare --mount is not permitted here: cannot hide the build tree"
  exit 0
fi
# A sanitizer build's options name suppression files in the source tree,
# which is hidden below: the files go along in the work directory.
for var in ASAN_OPTIONS LSAN_OPTIONS UBSAN_OPTIONS TSAN_OPTIONS; do
  value="${!var:-}"
  [[ "$value" == *"suppressions=$src/"* ]] || continue
  mkdir -p "$work/sanitizers"
  cp "$src"/tests/sanitizers/*.supp "$work/sanitizers/"
  export "$var=${value//suppressions=$src\/tests\/sanitizers\//suppressions=$work/sanitizers/}"
done
unshare --mount --map-root-user --propagation private bash "$work/run.sh" "$usr" "$etc" "$work" \
  "$port" "$models" "$build" "$src" 1 "$etc_error"
echo "install e2e ($mode): PASSED"
