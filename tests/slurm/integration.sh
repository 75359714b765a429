#!/bin/bash
# End-to-end check of `cyclo slurm` on a real Slurm: a private single-node cluster
# (tests/slurm/cluster.sh), studies/slurm_small.yaml submitted as a 3-task job array and its
# merge job; one task requeued and the merge job run again (both must change nothing); the
# merged database compared with the same study run locally: the same jobs and bit-identical
# metrics (the same binary).
#
#   tests/slurm/integration.sh [CYCLO]    # CYCLO: the cyclo binary (default build/release)
#
# Needs root (re-runs itself with `sudo -n` when that works). Exit 0 pass, 1 fail, 77 skip
# (slurm-wlm and munge missing and not installable). Leaves nothing running: the daemons
# are stopped by their pid files on every way out. The temporary directory is removed on
# success and kept (its path printed) on failure.
set -euo pipefail

src=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cyclo=${1:-$src/build/release/runner/cyclo}
timeout=${CYCLO_SLURM_TIMEOUT:-300}  # [s] for the jobs to finish

say() { echo "integration.sh: $*"; }
fail() { say "FAIL: $*" >&2; exit 1; }

if [ "$(id -u)" -ne 0 ]; then
  if sudo -n true 2>/dev/null; then exec sudo -n bash "${BASH_SOURCE[0]}" "$@"; fi
  say "SKIP: needs root (or sudo without a password) to run slurmd"
  exit 77
fi
[ -x "$cyclo" ] || fail "no cyclo binary at $cyclo"
cyclo=$(readlink -f "$cyclo")
command -v sqlite3 >/dev/null || fail "sqlite3 missing (tools/setup.sh installs it)"

start_time=$(date +%s.%N)
dir=$(mktemp -d /tmp/cyclo-slurm-test.XXXXXX)
finish() {
  local rc=$?
  "$src/tests/slurm/cluster.sh" stop "$dir/cluster" || true
  if [ "$rc" -eq 0 ]; then
    rm -rf "$dir"
  elif [ "$rc" -ne 77 ]; then
    for f in "$dir"/results/*.out "$dir"/cluster/*.log; do
      [ -f "$f" ] && { echo "---- $f"; tail -30 "$f"; }
    done >&2
    say "kept $dir for a look" >&2
  else
    rm -rf "$dir"
  fi
  exit "$rc"
}
trap finish EXIT
trap 'exit 130' INT TERM

"$src/tests/slurm/cluster.sh" start "$dir/cluster" || exit $?
export SLURM_CONF=$dir/cluster/slurm.conf
ready_time=$(date +%s.%N)

# The tasks' scratch: TMPDIR, exported to the jobs by sbatch; empty again when they are done.
mkdir -p "$dir/scratch"
out=$(cd "$dir" && TMPDIR=$dir/scratch "$cyclo" slurm "$src/studies/slurm_small.yaml" --tasks 3 \
  --submit --db "$dir/results/merged.db")
echo "$out"
array=$(sed -n 's/^submitted array job \([0-9]*\) .*/\1/p' <<<"$out")
merge=$(sed -n 's/.* and merge job \([0-9]*\) .*/\1/p' <<<"$out")
[ -n "$array" ] && [ -n "$merge" ] || fail "no job ids in the output of cyclo slurm --submit"

# Waits for job ID (an array job: every task) to complete, its `scontrol show job` line
# matching the pattern $3 too when given; fails on any other end.
wait_job() {
  local id=$1 what=$2 pattern=${3:-} i info states
  for ((i = 0; i < timeout * 2; i++)); do
    info=$(scontrol show job "$id" -o 2>/dev/null || true)
    states=$(sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' <<<"$info" | sort -u)
    case "$states" in
      COMPLETED) [ -z "$pattern" ] || grep -q -- "$pattern" <<<"$info" && return 0 ;;
      *FAILED* | *CANCELLED* | *TIMEOUT* | *NODE_FAIL* | *OUT_OF_MEMORY* | *BOOT_FAIL* | *DEADLINE* | *PREEMPTED*)
        fail "$what $id ended $(echo $states)" ;;
    esac
    sleep 0.5
  done
  fail "$what $id not completed after $timeout s (state: $(echo ${states:-unknown}))"
}

# The merge job starts after every task has ended.
wait_job "$merge" "merge job"
done_time=$(date +%s.%N)

# Every task of the array completed, one shard each, and the scratch is clean.
tasks=$(scontrol show job "$array" -o | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort | uniq -c)
say "array job $array tasks: $(echo $tasks)"
[ "$(scontrol show job "$array" -o | grep -c 'JobState=COMPLETED')" -eq 3 ] || fail "not every task completed"
for i in 0 1 2; do
  [ -f "$dir/results/results.shard-$i-of-3.db" ] || fail "no shard $i"
done
[ -z "$(ls -A "$dir/scratch")" ] || fail "scratch not cleaned: $(ls -A "$dir/scratch")"
grep -h "scratch $dir/scratch/cyclo-$array-" "$dir"/results/slurm-slurm_small-*.out >/dev/null ||
  fail "the tasks did not use \$TMPDIR as scratch"

# A task run again (scontrol requeue, as after a node failure) and the merge again: harmless.
scontrol requeue "${array}_1"
scontrol update JobId="${array}_1" StartTime=now  # a requeued job waits 2 minutes otherwise
wait_job "${array}_1" "requeued task" "Restarts=1 "
grep -q "2 already stored; nothing to run" "$dir/results/slurm-slurm_small-${array}_1.out" ||
  fail "the requeued task did not resume from its shard"
merge2=$(sbatch --parsable "$dir/results/slurm_small.merge.sbatch")
wait_job "${merge2%%;*}" "second merge job"
grep -q "jobs 0 added, 0 replaced, 6 kept" "$dir/results/slurm-slurm_small-merge-${merge2%%;*}.out" ||
  fail "the second merge changed something"
rerun_time=$(date +%s.%N)

# The same study run locally, without Slurm.
"$cyclo" run "$src/studies/slurm_small.yaml" --db "$dir/local.db" -j 2

dump() {
  sqlite3 "$1" "SELECT j.hash, j.status, coalesce(b.case_json, ''), j.case_diff FROM jobs j
                  LEFT JOIN cases b ON b.id = j.base ORDER BY j.hash;
                SELECT idx, job, status FROM v_slurm_small ORDER BY idx;"
}
dump "$dir/results/merged.db" >"$dir/merged.txt"
dump "$dir/local.db" >"$dir/local.txt"
diff "$dir/local.txt" "$dir/merged.txt" >&2 || fail "the merged database differs from the local run"
jobs=$(sqlite3 "$dir/results/merged.db" "SELECT COUNT(*) FROM jobs WHERE status = 'done'")
[ "$jobs" -eq 6 ] || fail "$jobs jobs done in the merged database, expected 6"
# Bit for bit: no row of the study's view in one that is not in the other (SQL compares
# the doubles).
differ=$(sqlite3 "$dir/results/merged.db" "ATTACH '$dir/local.db' AS l;
  SELECT (SELECT COUNT(*) FROM (SELECT * FROM v_slurm_small EXCEPT SELECT * FROM l.v_slurm_small))
       + (SELECT COUNT(*) FROM (SELECT * FROM l.v_slurm_small EXCEPT SELECT * FROM v_slurm_small));")
[ "$differ" -eq 0 ] || fail "$differ rows of the study differ between the merged and the local database"
metrics=$(sqlite3 "$dir/results/merged.db" "SELECT COUNT(*) * (SELECT COUNT(*) FROM metric_definitions) FROM jobs WHERE metric_set IS NOT NULL")

end_time=$(date +%s.%N)
seconds() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
say "PASS: $jobs jobs, $metrics metrics bit-identical to the local run; cluster up in" \
  "$(seconds "$start_time" "$ready_time") s, array and merge done in $(seconds "$ready_time" "$done_time") s," \
  "requeue and merge again in $(seconds "$done_time" "$rerun_time") s," \
  "total $(seconds "$start_time" "$end_time") s"
