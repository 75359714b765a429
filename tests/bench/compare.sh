#!/bin/sh
# The paper case's CPU time against the same benchmark built from another commit, in
# interleaved rounds (one run of each per round, alternating which goes first), since this
# machine's speed drifts by +-15% and is shared: prints each round, then the medians and
# the median of the rounds' ratios before / after.
#
#   tests/bench/compare.sh BEFORE_BENCH AFTER_BENCH [ROUNDS [POINTS]]
#   e.g. git worktree add /tmp/before <commit>; build its bench_simulate in
#   /tmp/before/build/release (with this tests/bench/simulate.cpp copied in if it predates
#   --runs), then
#   tests/bench/compare.sh /tmp/before/build/release/tests/bench_simulate \
#     build/release/tests/bench_simulate 9
set -eu
before=$1 after=$2 rounds=${3:-9} points=${4:-4000}
cpu() { "$1" --runs 1 --points "$points" | awk '{print $4}'; }
i=0 out=""
while [ "$i" -lt "$rounds" ]; do
  if [ $((i % 2)) -eq 0 ]; then b=$(cpu "$before"); a=$(cpu "$after")
  else a=$(cpu "$after"); b=$(cpu "$before"); fi
  echo "round $((i + 1)): before $b s, after $a s, ratio $(echo "$b $a" | awk '{printf "%.2f", $1 / $2}')"
  out="$out$b $a
"
  i=$((i + 1))
done
printf '%s' "$out" | awk -v n="$points" '
  { b[NR] = $1; a[NR] = $2; r[NR] = $1 / $2 }
  function median(v, k,   i, j, t) {
    for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (v[j] < v[i]) { t = v[i]; v[i] = v[j]; v[j] = t }
    return k % 2 ? v[(k + 1) / 2] : (v[k / 2] + v[k / 2 + 1]) / 2
  }
  END {
    mb = median(b, NR); minb = b[1]; ma = median(a, NR); mina = a[1]; mr = median(r, NR)
    printf "N = %d, %d rounds: before median %.3f s (min %.3f), after median %.3f s (min %.3f), ratio before/after median %.2f\n",
      n, NR, mb, minb, ma, mina, mr
  }'
