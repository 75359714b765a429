#!/usr/bin/env bash
# tools/setup.sh's source state, on a scratch git repository: it changes with every commit,
# every edit of a tracked file and every new untracked file (so a stale build is rebuilt),
# and not with an ignored file (a results database beside the sources).
set -u
source "$1/tools/setup.sh"
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
CYCLO_ROOT=$scratch
cd "$CYCLO_ROOT" || exit 1
git init -q . && git config user.email t@t && git config user.name t
printf 'int main() {}\n' > a.cpp && printf '*.db\n' > .gitignore
git add . && git commit -qm one
fail() { echo "FAIL: $*"; exit 1; }
s0=$(cyclo_source_state); [ -n "$s0" ] || fail "no state"
[ "$(cyclo_source_state)" = "$s0" ] || fail "the state is not stable"
printf 'x' > results.db
[ "$(cyclo_source_state)" = "$s0" ] || fail "an ignored file changed the state"
printf '// edit\n' >> a.cpp; s1=$(cyclo_source_state)
[ "$s1" != "$s0" ] || fail "an edit of a tracked file did not change the state"
printf 'int f();\n' > b.cpp; s2=$(cyclo_source_state)
[ "$s2" != "$s1" ] || fail "a new untracked file did not change the state"
printf 'int g();\n' > b.cpp
[ "$(cyclo_source_state)" != "$s2" ] || fail "an edit of an untracked file did not change the state"
git add b.cpp && s3a=$(cyclo_source_state)
[ "$s3a" != "$s2" ] || fail "a staged file did not change the state"
git commit -qm two; s3=$(cyclo_source_state)
[ "$s3" != "$s2" ] || fail "a commit did not change the state"
CYCLO_PACKAGES+=(extra-package)
[ "$(cyclo_source_state)" != "$s3" ] || fail "the package list did not change the state"
outside=$scratch/not-a-checkout && mkdir "$outside" && rm -rf "$scratch/.git"
CYCLO_ROOT=$outside && [ -z "$(cyclo_source_state)" ] || fail "outside a checkout: expected no state"
echo "PASS"
