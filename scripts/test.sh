#!/usr/bin/env bash
# README command 2 (and CI): set up a fresh Debian 12 machine, build, and run
# every test. Tests that need ../shared/data report "Skipped" without it.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${STAGECAP_BUILD_DIR:-$here/build}"
"$here/scripts/setup.sh" --with-test-tools
cd "$build_dir"
ctest --output-on-failure --no-tests=error -j "${STAGECAP_JOBS:-$(nproc)}" "$@"
