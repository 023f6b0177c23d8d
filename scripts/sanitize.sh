#!/usr/bin/env bash
# Sanitizer and valgrind runs of the C test suite (docs/robustness.md):
#  1. build-asan/: gcc, -DSTM_SANITIZE=ON (ASan + UBSan, no recovery), every ctest test
#     (the Catch2 suite, the fuzz corpus replay, the thread test, the stm tool test);
#  2. valgrind memcheck on the Release build of bootstrap (build/) for a subset of the
#     Catch2 suite and the corpus replay, failing on any error or definite leak;
#  3. build-tsan/: gcc -fsanitize=thread, the thread test only;
#  4. build-portable/: -DSTM_PORTABLE_KERNELS, the reconstruction kernels of machines
#     without SSE2 (GCC's vector extensions, no intrinsics, no AVX2) on this x86 machine:
#     the codec, golden and round-trip tests, which check its bits against the plain sum.
#   scripts/sanitize.sh [asan|valgrind|tsan|portable]...   (default: all four)
set -euo pipefail
cd "$(dirname "$0")/.."
steps=("$@")
[ ${#steps[@]} -gt 0 ] || steps=(asan valgrind tsan portable)
jobs=${STM_JOBS:-2}

asan() {
  echo "== ASan + UBSan: build-asan/"
  # -O1 -g: a quicker build than -O2, and still quick tests.
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_C_FLAGS="-O1 -g" \
    -DCMAKE_CXX_FLAGS="-O1 -g" -DSTM_SANITIZE=ON \
    -DSTM_BUILD_SHARED=OFF -DSTM_BUILD_BENCH=OFF -DSTM_BUILD_EXAMPLES=OFF >/dev/null
  cmake --build build-asan -j"$jobs"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  OPENBLAS_NUM_THREADS=1 \
    ctest --test-dir build-asan --output-on-failure -j"$jobs"
}

valgrind_run() {
  echo "== valgrind memcheck: build/"
  bash scripts/ensure_packages.sh valgrind
  [ -x build/tests/stm_tests ] || { echo "build/ is not built (run scripts/bootstrap.sh)" >&2; return 2; }
  local vg=(valgrind --quiet --error-exitcode=99 --leak-check=full
            --errors-for-leak-kinds=definite,indirect --show-leak-kinds=definite,indirect)
  export OPENBLAS_NUM_THREADS=1
  # The API contract, the container, the golden files and every robustness test
  # (allocation limits, every injected allocation or write failure, every cut and
  # byte change, bad encoder input).
  "${vg[@]}" build/tests/stm_tests "[api],[container],[golden],[robustness]"
  for t in decode random_access roundtrip; do
    "${vg[@]}" build/fuzz/fuzz_${t}_regression fuzz/corpus/$t 2>/dev/null ||
      { echo "valgrind: fuzz_${t}_regression failed" >&2; return 1; }
  done
  echo "valgrind: no error"
}

portable() {
  echo "== portable kernels: build-portable/ (no x86 intrinsics, no AVX2)"
  cmake -S . -B build-portable -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_C_FLAGS="-DSTM_PORTABLE_KERNELS" -DSTM_WERROR=ON -DSTM_BUILD_SHARED=OFF \
    -DSTM_BUILD_TOOLS=OFF -DSTM_BUILD_BENCH=OFF -DSTM_BUILD_EXAMPLES=OFF >/dev/null
  cmake --build build-portable -j"$jobs" --target stm_tests
  OPENBLAS_NUM_THREADS=1 build-portable/tests/stm_tests "[traj],[golden],[roundtrip]"
}

tsan() {
  echo "== ThreadSanitizer: build-tsan/ (thread test only)"
  cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=None \
    -DCMAKE_C_FLAGS="-O1 -g -fsanitize=thread" -DCMAKE_CXX_FLAGS="-O1 -g -fsanitize=thread" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" -DSTM_BUILD_SHARED=OFF \
    -DSTM_BUILD_TOOLS=OFF -DSTM_BUILD_BENCH=OFF -DSTM_BUILD_EXAMPLES=OFF >/dev/null
  cmake --build build-tsan -j"$jobs" --target stm_thread_test
  # TSan needs a fixed address-space layout on kernels with high mmap randomisation.
  local norand=()
  if setarch "$(uname -m)" -R true 2>/dev/null; then norand=(setarch "$(uname -m)" -R); fi
  local opts="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tests/tsan.supp"
  # OpenBLAS's own threads are off: the run sees only libstm's and the test's.
  TSAN_OPTIONS=$opts OPENBLAS_NUM_THREADS=1 "${norand[@]}" build-tsan/tests/stm_thread_test
  # And with OpenBLAS threads on (their races are suppressed, see tests/tsan.supp).
  TSAN_OPTIONS=$opts OPENBLAS_NUM_THREADS=2 "${norand[@]}" build-tsan/tests/stm_thread_test
}

for s in "${steps[@]}"; do
  start=$SECONDS
  case $s in
    asan) asan ;;
    valgrind) valgrind_run ;;
    tsan) tsan ;;
    portable) portable ;;
    *) echo "unknown step $s (asan, valgrind, tsan, portable)" >&2; exit 2 ;;
  esac
  echo "== $s took $((SECONDS - start)) s"
done
