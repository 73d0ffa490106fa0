#!/usr/bin/env bash
# README command 1: set up a fresh Debian 12 machine, build, and run the demo
# on the bundled default (no cameras, no outside data).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
build_dir="${STAGECAP_BUILD_DIR:-$here/build}"
exec "$build_dir/bin/stagecap" demo --out "$build_dir/demo" "$@"
