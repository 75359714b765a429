# Sourced by tools/cyclo, tools/test and the other tools: installs what cyclo needs on a
# Debian 12 machine and keeps a preset's build up to date. Build output goes to stderr so
# that stdout carries only results.

CYCLO_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

# Debian packages of every dependency (../shared/notes/debian-packages.md).
CYCLO_PACKAGES=(cmake ninja-build g++ git pkg-config libeigen3-dev libsqlite3-dev sqlite3
  libspdlog-dev libfmt-dev libyaml-cpp-dev libgtest-dev libgmock-dev libcli11-dev
  libbenchmark-dev libxxhash-dev python3 python3-numpy python3-matplotlib python3-pandas)

# What only the test suite needs (tools/test installs these; tools/cyclo does not): headless
# Chromium for tests/test_report.py; Clang, its libFuzzer and sanitizer runtime and OpenMP
# for the clang and fuzz presets; the aarch64 cross compiler and qemu-aarch64 for the
# aarch64 golden check.
CYCLO_TEST_PACKAGES=(chromium chromium-driver python3-selenium clang libclang-rt-14-dev libomp-dev
  g++-aarch64-linux-gnu qemu-user)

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

# What the build of the sources in the tree would depend on: git HEAD, every change to a
# tracked file, every untracked (and not ignored) file, and the package list. Empty when the
# tree is not a git checkout: then every call builds. A clean tree's state is HEAD and the
# package list as they are, from one git process (a process costs milliseconds here); a
# dirty tree's is a hash of HEAD, the diff and the untracked files' contents.
cyclo_source_state() {
  local status oid
  if [ -e "$CYCLO_ROOT/.git" ] &&
    status=$(git -C "$CYCLO_ROOT" status --porcelain=v2 --branch --untracked-files=all 2>/dev/null) &&
    [[ $status != [!#]* && $status != *$'\n'[!#]* ]]; then
    oid=${status#*branch.oid }
    echo "${oid%%$'\n'*} ${CYCLO_PACKAGES[*]}"
    return 0
  fi
  (cd "$CYCLO_ROOT" && git rev-parse --is-inside-work-tree >/dev/null 2>&1 || exit 0
   { git rev-parse HEAD && git diff HEAD --binary &&
     git ls-files --others --exclude-standard -z | xargs -0 -r cat --
     echo "${CYCLO_PACKAGES[*]}"; } 2>/dev/null | sha1sum | cut -c1-40)
}

# Configures (when needed) and builds PRESET. A stamp of the source state the last build
# was made from lets an up-to-date call skip both the package check and the build (the
# provenance of every stored job comes from the build: any edit, tracked or not, builds).
cyclo_build() {
  local preset=$1 state stamp="$CYCLO_ROOT/build/$1/.cyclo-source-state"
  state=$(cyclo_source_state)
  local saved=""
  [ -f "$stamp" ] && IFS= read -r saved <"$stamp"
  if [ -n "$state" ] && [ "$saved" = "$state" ]; then
    return 0
  fi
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
  [ -n "$state" ] && echo "$state" >"$stamp"
  return 0
}
