#!/usr/bin/env bash
# Fuzz every reader of outside input (tests/fuzz) with libFuzzer under
# AddressSanitizer and UndefinedBehaviorSanitizer, SECONDS each (default 60).
#
#   scripts/fuzz.sh [SECONDS] [HARNESS...]
#   scripts/fuzz.sh --smoke     what CI runs (scripts/test.sh): every harness
#                               a fixed number of runs from its seeds
#
# Builds the harnesses with Clang in build-asan (STAGECAP_SANITIZE_BUILD_DIR;
# the same build `scripts/test.sh --sanitize address,undefined` uses), seeds
# each corpus from the checked-in seeds and regressions plus real files of the
# project and this machine (configs, a generated session, Debian's BVH clips,
# ../shared/data where present), runs them two at a time and prints per
# harness: executions, coverage (features), corpus size and findings. A
# crash, leak, sanitizer report or timeout leaves its input in
# build-asan/fuzz/findings/<harness>/: add it to tests/fuzz/regressions/<harness>/
# with the fix (CTest replays every regression input in every build).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
smoke=0
if [[ "${1:-}" == "--smoke" ]]; then smoke=1; shift; fi
seconds="${1:-60}"
shift || true
if [[ $smoke -eq 1 ]]; then
  # The smoke runs 3000 inputs a harness: at -O0 the build takes half the
  # time of -O1, which matters more on a clean CI machine than the runs' speed.
  build_dir="${STAGECAP_FUZZ_SMOKE_BUILD_DIR:-$here/build-fuzz-smoke}"
  opt="-O0"
  tests=OFF
else
  build_dir="${STAGECAP_SANITIZE_BUILD_DIR:-$here/build-asan}"
  opt="-O1 -g1"
  tests=ON
fi
jobs="${STAGECAP_JOBS:-$(nproc)}"
# The harness list is tests/fuzz/CMakeLists.txt's (NAME:library entries).
mapfile -t all < <(sed -n 's/^  \([a-z_0-9]*\):[a-z]*$/\1/p;s/^  \([a-z_0-9]*\):[a-z]*)$/\1/p' \
  "$here/tests/fuzz/CMakeLists.txt")
if [[ $# -gt 0 ]]; then harnesses=("$@"); else harnesses=("${all[@]}"); fi

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ missing (scripts/setup.sh --with-test-tools)" >&2; exit 1; }
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
# The configuration of scripts/test.sh --sanitize address,undefined (same
# directory); the smoke's has no tests and -O0. The cache serves any
# checkout path (CCACHE_BASEDIR, CCACHE_NOHASHDIR).
export CCACHE_BASEDIR="$here" CCACHE_NOHASHDIR=1
if [[ ! -f "$build_dir/build.ninja" ]]; then
  CC=clang CXX=clang++ cmake -S "$here" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$opt -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=$opt -DNDEBUG" \
    -DSTAGECAP_SANITIZE=address,undefined -DSTAGECAP_FUZZ=ON -DSTAGECAP_BUILD_TESTS=$tests "${launcher[@]}"
fi
targets=()
for h in "${harnesses[@]}"; do targets+=("fuzz_$h"); done
cmake --build "$build_dir" -j "$jobs" --target "${targets[@]}"

if [[ $smoke -eq 1 ]]; then
  cd "$build_dir"
  exec ctest --output-on-failure --no-tests=error -j "$jobs" -L fuzz
fi

work="$build_dir/fuzz"
mkdir -p "$work"
seed_files() {  # harness -> real files of its kind on this machine
  case "$1" in
    bvh) ls /usr/share/assimp/models/BVH/*.bvh "$here"/../shared/data/motion/*/*.bvh 2>/dev/null | head -6 ;;
    obj) ls "$here"/../shared/data/actor/*/*.obj 2>/dev/null | head -2 ;;
    mhclo) find "$here"/../shared/data/actor -name '*.mhclo' 2>/dev/null | head -4 ;;
    calibration_toml) ls "$here"/tests/data/*.toml "$here"/../shared/data/real/*/calibration/*.toml 2>/dev/null ;;
    scenario) ls "$here"/config/scenarios/*.yaml "$here"/tests/data/sim_*.yaml ;;
    studio_config) ls "$here"/config/studios/*.yaml "$here"/config/studio-gige-4cams.yaml "$here"/tests/data/studio_*.yaml ;;
    service_config) ls "$here"/config/replay-demo.yaml "$here"/tests/data/daemon_*.yaml "$here"/deploy/*.yaml 2>/dev/null ;;
    openpose_json) find "$here"/../shared/data/real -name '*.json' 2>/dev/null | head -4 ;;
    trc) find "$here"/../shared/data/real -name '*.trc' 2>/dev/null | head -2 ;;
    pose_jsonl) ls "$here"/build/test_fixtures/sim_switch/{detections,gt/joints2d}/cam_01.jsonl \
      "$here"/build/test_fixtures/sim_switch/gt/joints3d.jsonl 2>/dev/null ;;
  esac
}
generated_seeds() {  # harness corpus: seeds built from a generated session
  local session="$here/build/test_fixtures/sim_switch"
  [[ "$1" == session && -f "$session/session.yaml" ]] || return 0
  { cat "$session/session.yaml"; printf -- "\n--- index\n"; head -40 "$session/cameras/cam_01.csv"; } \
    > "$2/generated_session.txt"
}
run_one() {
  local h="$1"
  local corpus="$work/corpus/$h" findings="$work/findings/$h"
  mkdir -p "$corpus" "$findings"
  cp -n "$here/tests/fuzz/seeds/$h"/* "$corpus/" 2>/dev/null || true
  [[ -d "$here/tests/fuzz/regressions/$h" ]] && cp -n "$here/tests/fuzz/regressions/$h"/* "$corpus/" 2>/dev/null || true
  while read -r f; do [[ -f "$f" ]] && cp -n "$f" "$corpus/$(basename "$(dirname "$f")")_$(basename "$f")" 2>/dev/null || true; done < <(seed_files "$h")
  generated_seeds "$h" "$corpus"
  local status=0
  (cd "$findings" && "$build_dir/fuzz/fuzz_$h" -max_total_time="$seconds" -max_len=65536 \
    -rss_limit_mb=2048 -timeout=20 -print_final_stats=1 -artifact_prefix="$findings/" "$corpus") \
    > "$work/$h.log" 2>&1 || status=$?
  local execs features units
  execs=$(awk '/stat::number_of_executed_units/ {print $2}' "$work/$h.log")
  features=$(grep -o 'ft: [0-9]*' "$work/$h.log" | tail -1 | awk '{print $2}')
  units=$(ls "$corpus" | wc -l)
  local found
  found=$(find "$findings" -type f | wc -l)
  printf "%-20s executions %10s  features %6s  corpus %5s  findings %s%s\n" "$h" "${execs:-?}" \
    "${features:-?}" "$units" "$found" "$([[ $status -ne 0 ]] && echo "  (exit $status: $work/$h.log)")"
}
export -f run_one seed_files generated_seeds
export build_dir work here seconds
echo "fuzz.sh: ${#harnesses[@]} harnesses, ${seconds} s each, $jobs at a time (logs in $work)"
printf "%s\n" "${harnesses[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one {}' | tee "$work/summary.txt"
! grep -q "findings [1-9]" "$work/summary.txt"
