#!/usr/bin/env bash
# README command 2 (and CI): set up a fresh Debian 12 machine, build, and run
# every test. Tests that need ../shared/data report "Skipped" without it.
#
#   scripts/test.sh [CTEST ARGS...]
#   scripts/test.sh --sanitize address,undefined [CTEST ARGS...]
#   scripts/test.sh --sanitize thread [CTEST ARGS...]
#
# --sanitize builds with Clang and that -fsanitize= list in its own build
# directory (build-asan: address and/or undefined, shared with
# scripts/fuzz.sh; build-tsan: thread) and runs the tests there: all of them
# under AddressSanitizer/UndefinedBehaviorSanitizer; under ThreadSanitizer
# the threaded parts (acquisition, synchronizer, recorder, pipeline,
# publisher, service: the pipeline* and acquisition* tests and the service
# end-to-end tests). Any report fails its test (halt_on_error). The default
# run (no CTest arguments) ends with scripts/fuzz.sh --smoke.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${STAGECAP_BUILD_DIR:-$here/build}"
jobs="${STAGECAP_JOBS:-$(nproc)}"
sanitize=""
if [[ "${1:-}" == "--sanitize" ]]; then
  sanitize="${2:?--sanitize needs a list: address,undefined or thread}"
  shift 2
fi

if [[ -z "$sanitize" ]]; then
  "$here/scripts/setup.sh" --with-test-tools
  cd "$build_dir"
  ctest --output-on-failure --no-tests=error -j "$jobs" "$@"
  # Every fuzz harness, a fixed number of runs under ASan/UBSan (Clang build
  # in build-asan; setup.sh --with-test-tools installed Clang).
  [[ $# -eq 0 ]] && "$here/scripts/fuzz.sh" --smoke
  exit 0
fi

"$here/scripts/setup.sh" --with-test-tools --no-build
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
case "$sanitize" in
  thread)
    sdir="${STAGECAP_SANITIZE_BUILD_DIR:-$here/build-tsan}"
    fuzz=OFF
    # The threaded parts: their test programs and the two daemons' binaries.
    targets=(stagecap stagecapd test_pipeline test_pipeline_live test_acquisition_sync
      test_acquisition_frame test_acquisition_aravis test_acquisition_gige test_acquisition_v4l2
      test_acquisition_record bench_session)
    selection=(-R "^(pipeline|pipeline_live|acquisition_[a-z0-9]*):|^service: |^fixture: ")
    ;;
  address|undefined|address,undefined|undefined,address)
    sdir="${STAGECAP_SANITIZE_BUILD_DIR:-$here/build-asan}"
    fuzz=ON
    targets=(all)
    selection=()
    ;;
  *) echo "test.sh: --sanitize: expected address,undefined or thread, got '$sanitize'" >&2; exit 2 ;;
esac
# -O1 -g1: a third less compile time than -O2 -g, line numbers in the reports.
# CCACHE_BASEDIR, CCACHE_NOHASHDIR: the cache serves any checkout path.
export CCACHE_BASEDIR="$here" CCACHE_NOHASHDIR=1
CC=clang CXX=clang++ cmake -S "$here" -B "$sdir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
  -DSTAGECAP_SANITIZE="$sanitize" -DSTAGECAP_FUZZ=$fuzz -DSTAGECAP_BUILD_TESTS=ON "${launcher[@]}"
cmake --build "$sdir" -j "$jobs" --target "${targets[@]}"
# Reports are errors; suppressions only for third-party code (each with its reason).
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=1:suppressions=$here/tests/sanitizers/asan.supp${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$here/tests/sanitizers/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$here/tests/sanitizers/ubsan.supp${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$here/tests/sanitizers/tsan.supp${TSAN_OPTIONS:+:$TSAN_OPTIONS}"
# The end-to-end scripts stretch their time windows by this factor (the
# sanitized daemon tracks about 3x (ASan) and 5-15x (TSan) slower).
case "$sanitize" in thread) scale=8 ;; *) scale=3 ;; esac
export STAGECAP_TEST_TIME_SCALE="${STAGECAP_TEST_TIME_SCALE:-$scale}"
cd "$sdir"
# The fuzz smoke belongs to scripts/fuzz.sh's runs, not to this one.
ctest --output-on-failure --no-tests=error -j "$jobs" -LE fuzz "${selection[@]}" "$@"
