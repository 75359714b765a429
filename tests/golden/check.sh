#!/usr/bin/env bash
# tests/golden/check.sh GOLDEN_JOBS GOLDEN (host GOLDEN_ENGINE | clang | aarch64): the nightly
# study against its golden file, computed by another build (tests/CMakeLists.txt); run from
# the source directory. host: the engine-only program of this build; clang: the same
# program built by Clang (the clang preset); aarch64: the same program of the aarch64
# preset under qemu-aarch64. Builds the preset first (configured on first use, then incremental).
# Exit 77 when its compiler or qemu is not installed.
set -uo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../../tools/setup.sh"
jobs_exe=$1 golden=$2 kind=$3 only=()

require() {
  for tool in "$@"; do
    command -v "$tool" >/dev/null ||
      { echo "skipped: $tool is not installed (tools/test installs it)"; exit 77; }
  done
}

build() {
  local start=$SECONDS
  cyclo_build "$1" || { echo "the $1 preset failed to build"; exit 1; }
  echo "$1 preset built in $((SECONDS - start)) s"
}

case $kind in
  host) engine=("$4") ;;
  clang)
    require clang++
    build clang
    engine=("$CYCLO_ROOT/build/clang/tests/golden/golden_engine") ;;
  aarch64)
    require aarch64-linux-gnu-g++ qemu-aarch64
    build aarch64
    # Member 0 of each design point: the members run the same code from another start, and
    # under qemu every job costs about 30 times its native time.
    engine=(qemu-aarch64 "$CYCLO_ROOT/build/aarch64/tests/golden/golden_engine")
    only=(--first-members) ;;
  *) echo "usage: check.sh GOLDEN_JOBS GOLDEN (host GOLDEN_ENGINE | clang | aarch64)"; exit 2 ;;
esac
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$jobs_exe" "$golden" >"$tmp/jobs.txt" || exit 1
"${engine[@]}" "$tmp/jobs.txt" "$golden" "${only[@]}"
