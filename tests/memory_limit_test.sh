#!/usr/bin/env bash
# Under an address-space limit every run of `stm encode` and `stm decode` ends: exit 0,
# or exit 2 with "out of memory" in its message; never a hang (OpenBLAS retrying its
# failed mmap for ever, or its threads hanging the exit), a crash or a signal, and no
# file left behind by a failed run (issue 19 row 10; tools/cli_blas.c,
# docs/robustness.md).
#
# Usage: memory_limit_test.sh STM_BINARY SHARED_DATA_DIR [DATA_SET]
# Limits 60 MB, 100 MB, 150 MB, 300 MB and 1 GB (ulimit -v); OPENBLAS_NUM_THREADS
# unset, 1 and 4; encode with --threads 1 and 4; each run under `timeout 60`
# (STM_MEMORY_LIMIT_TIMEOUT seconds).  At 1 GB every run must succeed.  Exit 77
# (skipped) when ulimit -v cannot be set or the data is absent.  Before the fix 27 of
# the 45 runs hung or died of OpenBLAS's SIGINT (exit 130).
set -u
stm=$(readlink -f "$1")
data=$(readlink -f "$2")
set_name=${3:-bone}
limit_s=${STM_MEMORY_LIMIT_TIMEOUT:-60} # seconds a run may take
mesh=$data/$set_name/$set_name.obj
cache=$data/$set_name/$set_name.pc2

if ! (ulimit -v 1000000) 2>/dev/null; then
  echo "SKIP: ulimit -v cannot be set here"
  exit 77
fi
if [ ! -r "$mesh" ] || [ ! -r "$cache" ]; then
  echo "SKIP: no $set_name data in $data"
  exit 77
fi
command -v timeout >/dev/null || { echo "SKIP: no timeout command"; exit 77; }
# A sanitizer build reserves its shadow memory at start: no run under a limit.
if (ulimit -v 1000000; "$stm" --version 2>&1) | grep -q Sanitizer; then
  echo "SKIP: $stm is a sanitizer build (its shadow memory does not fit under ulimit -v)"
  exit 77
fi

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The file that every decode reads, encoded without a limit.
if ! OPENBLAS_NUM_THREADS=1 "$stm" encode --mesh "$mesh" "$cache" -o "$work/ref.stm" -q \
     >/dev/null 2>"$work/ref.err"; then
  echo "FAIL: the unlimited encode failed: $(cat "$work/ref.err")"
  exit 1
fi

failures=0
runs=0
ok_runs=0
oom_runs=0

# check LIMIT_KB OB THREADS WHAT OUTPUT -- ARGS...: one run in an empty directory,
# which holds OUTPUT alone after a success and nothing after a failure.
check() {
  local lim=$1 ob=$2 th=$3 what=$4 output=$5
  shift 6
  local dir="$work/run" rc out left
  rm -rf "$dir"
  mkdir "$dir"
  local envs=(env -u OPENBLAS_NUM_THREADS)
  [ "$ob" = unset ] || envs=(env OPENBLAS_NUM_THREADS="$ob")
  (
    cd "$dir" || exit 99
    ulimit -v "$lim" || exit 98
    exec timeout -k 5 "$limit_s" "${envs[@]}" "$@"
  ) >"$work/out" 2>&1
  rc=$?
  out=$(head -c 400 "$work/out" | tr '\n' ' ')
  runs=$((runs + 1))
  local label="$what at ${lim} KB, OPENBLAS_NUM_THREADS=$ob"
  [ "$what" = decode ] || label="$label, --threads $th"
  if [ $rc -eq 0 ]; then
    ok_runs=$((ok_runs + 1))
    left=$(ls -A "$dir")
    if [ "$left" != "$output" ]; then
      echo "FAIL: $label: exit 0 but the directory holds: $left"
      failures=$((failures + 1))
    fi
  elif [ $rc -eq 2 ] && grep -q "out of memory" "$work/out"; then
    oom_runs=$((oom_runs + 1))
    left=$(ls -A "$dir")
    if [ -n "$left" ]; then
      echo "FAIL: $label: failed but left: $left"
      failures=$((failures + 1))
    fi
  elif [ $rc -eq 124 ] || [ $rc -eq 137 ]; then
    echo "FAIL: $label: still running after $limit_s s (killed): $out"
    failures=$((failures + 1))
  else
    echo "FAIL: $label: exit $rc: $out"
    failures=$((failures + 1))
  fi
  if [ "$lim" -ge 1000000 ] && [ $rc -ne 0 ]; then
    echo "FAIL: $label: must succeed at this limit (exit $rc: $out)"
    failures=$((failures + 1))
  fi
}

for lim in 60000 100000 150000 300000 1000000; do
  for ob in unset 1 4; do
    for th in 1 4; do
      check $lim $ob $th encode out.stm -- "$stm" encode --mesh "$mesh" "$cache" \
        -o out.stm --threads "$th" -q
    done
    # decode has no --threads: its work is one thread's.
    check $lim $ob 1 decode out.pc2 -- "$stm" decode "$work/ref.stm" -o out.pc2 --quiet
  done
done

echo "$runs runs: $ok_runs succeeded, $oom_runs out of memory, $failures failures"
if [ $oom_runs -eq 0 ]; then
  echo "FAIL: no run met the limit (60 MB should not be enough to encode)"
  failures=$((failures + 1))
fi
[ $failures -eq 0 ]
