#!/usr/bin/env bash
# tests/fuzz/run.sh FUZZ_BUILD_DIR TARGET (--runs N | --seconds S): one libFuzzer target of
# the fuzz preset (study, case or series) from its seed corpus, then every input of
# tests/fuzz/regressions/TARGET_* once. --runs N: N inputs from a fixed seed, as the test
# suite runs it (tests/CMakeLists.txt); --seconds S: S seconds on the corpus kept in
# FUZZ_BUILD_DIR/corpus/TARGET, which grows from run to run (tools/fuzz). Inputs that crash,
# hang (30 s) or, with --seconds, take over 1 s are kept in FUZZ_BUILD_DIR/artifacts/.
#
# Seeds: study, the study files of studies/; case, the case files of studies/cases, alone
# and with --set lines; series, tests/fuzz/seeds/series_*.bin, two series that `cyclo run`
# stored for studies/cases/paper.yaml (first line the columns_json, then the data BLOB).
set -uo pipefail
build=$1 target=$2 mode=$3 amount=$4
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
exe=$build/tests/fuzz/fuzz_$target
if [ ! -x "$exe" ]; then
  command -v clang++ >/dev/null || { echo "skipped: clang++ is not installed (tools/test installs it)"; exit 77; }
  echo "run.sh: no $exe (build the fuzz preset)"
  exit 1
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
seeds=$tmp/seeds
mkdir -p "$seeds" "$build/artifacts"
case $target in
  study) cp "$root"/studies/*.yaml "$root"/studies/nightly/*.yaml "$root"/studies/paper/*.yaml "$seeds" ;;
  case)
    for f in "$root"/studies/cases/*.yaml; do
      cp "$f" "$seeds"
      { cat "$f"; printf -- '--set profile.points=600\n--set solver.integrator=rk4\n--set metrics.window=[0.1, 0.2]\n'; } \
        >"$seeds/set_$(basename "$f")"
    done ;;
  series) cp "$root"/tests/fuzz/seeds/series_*.bin "$seeds" ;;
  *) echo "run.sh: unknown target $target (study, case or series)"; exit 2 ;;
esac

# -timeout: an input that runs for 30 s is a hang.
flags=(-timeout=30 -artifact_prefix="$build/artifacts/$target-" -print_final_stats=1)
[ "$target" = series ] || flags+=(-dict="$root/tests/fuzz/yaml.dict")
status=0
start=$SECONDS
if [ "$mode" = --runs ]; then
  mkdir -p "$tmp/corpus"
  "$exe" "${flags[@]}" -seed=1 -runs="$amount" "$tmp/corpus" "$seeds" >"$tmp/log" 2>&1 || status=1
else
  mkdir -p "$build/corpus/$target"
  rm -f "$build/artifacts/$target"-slow-unit-*  # the last run's
  "$exe" "${flags[@]}" -max_total_time="$amount" -report_slow_units=1 "$build/corpus/$target" "$seeds" \
    >"$tmp/log" 2>&1 || status=1
fi
if [ $status -ne 0 ]; then
  tail -n 60 "$tmp/log"
  echo "fuzz $target: FAILED; the input is kept in $build/artifacts/ (add it to tests/fuzz/regressions/${target}_NAME)"
fi
runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$tmp/log")
echo "fuzz $target: ${runs:-?} inputs in $((SECONDS - start)) s from $(ls "$seeds" | wc -l) seeds"
if [ "$mode" = --seconds ]; then
  slow=$(sed -n 's/^Slowest unit: \([0-9]*\) s.*/\1/p' "$tmp/log" | sort -n | tail -1)
  [ -n "$slow" ] && echo "fuzz $target: an input took $slow s (over 1 s): $(ls "$build"/artifacts/"$target"-slow-unit-* 2>/dev/null | tr '\n' ' ')"
fi

# The regression corpus: every input that ever crashed or hung, each run once.
regressions=("$root"/tests/fuzz/regressions/"$target"_*)
if [ -e "${regressions[0]}" ]; then
  if "$exe" "${flags[@]}" "${regressions[@]}" >"$tmp/log" 2>&1; then
    echo "fuzz $target: ${#regressions[@]} regression inputs pass"
  else
    tail -n 60 "$tmp/log"
    echo "fuzz $target: a regression input FAILED: $(sed -n 's/^Running: //p' "$tmp/log" | tail -n 1)"
    status=1
  fi
fi
exit $status
