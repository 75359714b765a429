# Sourced by tools/cyclo, tools/test and the other tools: installs what cyclo needs on a
# Debian 12 machine and keeps a preset's build up to date. Build output goes to stderr so
# that stdout carries only results.

CYCLO_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

# Debian packages of every dependency (../shared/notes/debian-packages.md).
CYCLO_PACKAGES=(cmake ninja-build g++ git pkg-config libeigen3-dev libsqlite3-dev sqlite3
  libspdlog-dev libfmt-dev libyaml-cpp-dev libgtest-dev libgmock-dev libcli11-dev
  libbenchmark-dev python3 python3-numpy python3-matplotlib)

# What only the test suite needs (tools/test installs these; tools/cyclo does not): Clang,
# its libFuzzer and sanitizer runtime and OpenMP for the clang and fuzz presets; the aarch64
# cross compiler and qemu-aarch64 for the aarch64 golden check.
CYCLO_TEST_PACKAGES=(clang libclang-rt-14-dev libomp-dev g++-aarch64-linux-gnu qemu-user)

cyclo_as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

# Installs the packages in "$@" that are missing (one apt-get run for all of them).
cyclo_install_packages() {
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "cyclo: installing Debian packages: ${missing[*]}" >&2
  cyclo_as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq >&2 &&
    cyclo_as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      "${missing[@]}" >&2
}

# Configures (when needed) and builds PRESET; ninja makes a no-op build cheap.
cyclo_build() {
  local preset=$1
  cyclo_install_packages "${CYCLO_PACKAGES[@]}" || return 1
  if [ ! -f "$CYCLO_ROOT/build/$preset/build.ninja" ]; then
    (cd "$CYCLO_ROOT" && cmake --preset "$preset" >&2) || return 1
  fi
  local log
  log=$(mktemp)
  if ! (cd "$CYCLO_ROOT" && cmake --build --preset "$preset" >"$log" 2>&1); then
    cat "$log" >&2
    rm -f "$log"
    return 1
  fi
  local compiled
  compiled=$(grep -c 'Building' "$log" || true)
  [ "$compiled" -gt 0 ] && echo "cyclo: rebuilt ($compiled files compiled)" >&2
  rm -f "$log"
  return 0
}
