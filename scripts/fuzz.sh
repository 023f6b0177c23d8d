#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang-14 (ASan + UBSan) into build-fuzz/
# and runs each for SECONDS seconds (default 60), one process each, starting from the
# checked-in corpus fuzz/corpus/<target>/ (read-only: new inputs go to a scratch
# folder).  A crash leaves its input as build-fuzz/artifacts/<target>/crash-*: add it
# to fuzz/corpus/<target>/ once fixed, so that ctest replays it forever
# (docs/robustness.md).
#   scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(decode random_access roundtrip)
cc=${STM_FUZZ_CC:-clang-14}
cxx=${STM_FUZZ_CXX:-clang++-14}
[ -n "${STM_FUZZ_CC:-}" ] || bash scripts/ensure_packages.sh clang-14 libclang-rt-14-dev

cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" \
  -DSTM_FUZZ=ON -DSTM_SANITIZE=ON -DSTM_BUILD_SHARED=OFF -DSTM_BUILD_TESTS=OFF \
  -DSTM_BUILD_TOOLS=OFF -DSTM_BUILD_BENCH=OFF -DSTM_BUILD_EXAMPLES=OFF >/dev/null
cmake --build build-fuzz -j2 --target "${targets[@]/#/fuzz_}"

# OpenBLAS threads only add noise to a single-process fuzzer.
export OPENBLAS_NUM_THREADS=1
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
for t in "${targets[@]}"; do
  work=build-fuzz/corpus/$t
  art=build-fuzz/artifacts/$t
  mkdir -p "$work" "$art"
  echo "== fuzz_$t for ${seconds}s"
  if ! build-fuzz/fuzz/fuzz_$t -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=25 \
        -max_len=65536 -print_final_stats=1 -artifact_prefix="$art/" \
        "$work" "fuzz/corpus/$t" 2>build-fuzz/fuzz_$t.log; then
    status=1
    echo "fuzz_$t FAILED; its input is in $art/; log build-fuzz/fuzz_$t.log:" >&2
    tail -60 build-fuzz/fuzz_$t.log >&2
  fi
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|^#[0-9]+.*DONE" \
    build-fuzz/fuzz_$t.log || true
done
exit $status
