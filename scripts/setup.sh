#!/usr/bin/env bash
# stagecap setup: installs every dependency from Debian's packages, then
# configures and builds (Release, Ninja, ccache when present) into build/.
#
#   scripts/setup.sh            install + configure + build
#   scripts/setup.sh --no-build install only
#   scripts/setup.sh --no-install configure + build only
#   scripts/setup.sh --with-test-tools  also what only the tests use (Blender,
#                               to check that our BVH imports and the live
#                               add-on, large, with Xvfb for its event loop;
#                               lintian, to check the Debian package; oscdump
#                               from liblo-tools, to decode the VMC output;
#                               Chromium with its driver and Selenium, for
#                               the web monitor's browser test; Clang with
#                               libFuzzer, for the fuzz harnesses and the
#                               sanitizer builds)
#
# Idempotent: packages already installed are skipped by apt; an existing
# build tree is reused. Works as root and through sudo.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
do_install=1
do_build=1
with_test_tools=0
build_type="${STAGECAP_BUILD_TYPE:-Release}"
build_dir="${STAGECAP_BUILD_DIR:-$here/build}"
for arg in "$@"; do
  case "$arg" in
    --no-build) do_build=0 ;;
    --no-install) do_install=0 ;;
    --with-test-tools) with_test_tools=1 ;;
    *) echo "setup.sh: unknown option '$arg'" >&2; exit 2 ;;
  esac
done

# Debian 12 packages. Keep sorted; every library stagecap links is here.
packages=(
  aravis-tools           # arv-fake-gv-camera-0.8: fake GigE camera for the loopback tests
  assimp-testmodels      # CMU BVH clips used by the default scenarios
  build-essential
  catch2                 # v2: catch2/catch.hpp, Catch2::Catch2WithMain
  ccache
  cmake
  cppzmq-dev             # CMake target cppzmq
  libaravis-dev          # aravis-0.8 (needs libusb-1.0-0-dev for pkg-config)
  libceres-dev
  libcpp-httplib-dev     # the web monitor's HTTP server (MIT; libcpp-httplib0.11)
  libcli11-dev
  libeigen3-dev
  libfmt-dev
  liblo-dev              # OSC encoding of the VMC output (LGPL-2.1+, linked dynamically)
  libonnx-dev            # reads the converted ONNX models for XNNPACK (MIT)
  libopencv-contrib-dev   # opencv2/aruco: ChArUco boards (calibration)
  libopencv-dev
  libprotobuf-dev
  libpthreadpool-dev     # XNNPACK's thread pool (BSD)
  libspdlog-dev          # compiled spdlog on external fmt
  libtbb-dev             # oneTBB 2021
  libtomlplusplus-dev
  libusb-1.0-0-dev
  libv4l-dev
  libxnnpack-dev         # the BlazePose landmark net's CPU runtime (BSD; libs/detection/xnnpack_net.h)
  libyaml-cpp-dev        # CMake target yaml-cpp
  libzmq3-dev
  ninja-build
  nlohmann-json3-dev     # JSON: pose files (jsonl), OpenPose keypoints
  pkg-config
  protobuf-compiler
  python3-flatbuffers    # tools/models: reads the TFLite flatbuffers
  python3-numpy          # tools/models: weights, reference interpreter
  python3-onnx           # tools/models: writes the ONNX models
  python3-protobuf       # tools/python/stagecap_subscribe.py (bindings from the .proto)
  python3-zmq            # tools/python/stagecap_subscribe.py
)
# Only the tests need these (scripts/test.sh passes --with-test-tools).
if [[ $with_test_tools -eq 1 ]]; then
  packages+=(blender)  # headless BVH import check of `stagecap sub --bvh`
  packages+=(lintian)  # the Debian package's check (tests/install_e2e.sh deb)
  packages+=(clang libclang-rt-14-dev)  # libFuzzer and the sanitizers (scripts/fuzz.sh, test.sh --sanitize)
  packages+=(liblo-tools)  # oscdump: a receiver that is not ours decodes the VMC output
  packages+=(xvfb xauth)   # xvfb-run: Blender's event loop (the live add-on's timer) needs a display
  packages+=(chromium chromium-driver python3-selenium)  # the web monitor in a real browser
fi
# npm fetches the BlazePose model package (tools/models/fetch_models.sh);
# Debian's npm only where the machine has none (e.g. from Node.js).
command -v npm >/dev/null || packages+=(npm)

if [[ $do_install -eq 1 ]]; then
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [[ ${#missing[@]} -gt 0 ]]; then
    sudo_cmd=()
    if [[ $(id -u) -ne 0 ]]; then
      command -v sudo >/dev/null || { echo "setup.sh: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
      sudo_cmd=(sudo)
    fi
    echo "setup.sh: installing ${missing[*]}"
    "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q
    "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
  else
    echo "setup.sh: all Debian packages present"
  fi
fi

if [[ $do_build -eq 1 ]]; then
  launcher=()
  if command -v ccache >/dev/null; then
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
    # Paths under the checkout hashed relative to it: a clean clone elsewhere
    # (CI) reuses the cache.
    export CCACHE_BASEDIR="$here"
  fi
  cmake -S "$here" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" "${launcher[@]}"
  # 2 cores: do not oversubscribe memory with heavy template code.
  cmake --build "$build_dir" -j "${STAGECAP_JOBS:-$(nproc)}"
fi
