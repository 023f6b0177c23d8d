#!/usr/bin/env bash
# Runs the segmentation benchmark (adaptive vs fixed blocks, the paper's Table 1 rows)
# and renders docs/benchmarks-segmentation.md from bench/results/segmentation.json.
# OPENBLAS_NUM_THREADS=1 so that the only parallelism is libstm's own THREADS.
# Usage: bench/run_bench_segmentation.sh [BUILD_DIR] [REPEAT]
#   BUILD_DIR default: build-bench (configured and built here if missing)
#   REPEAT    default: 5 (median of that many runs per timing)
# Env: STM_BENCH_THREADS (default 2) = THREADS of the parallel encode timing;
#      STM_BENCH_REBUILD=0 skips the (incremental) rebuild.
# Takes about 2-4 minutes on a quiet 2-core machine.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
build=${1:-$root/build-bench}
repeat=${2:-5}
if [ ! -x "$build/bench/bench_segmentation" ] || [ "${STM_BENCH_REBUILD:-1}" = 1 ]; then
  if [ ! -f "$build/CMakeCache.txt" ]; then
    cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSTM_BUILD_TESTS=OFF
  fi
  cmake --build "$build" -j"$(nproc)" --target bench_segmentation
fi
mkdir -p "$here/results"
OPENBLAS_NUM_THREADS=1 "$build/bench/bench_segmentation" --repeat "$repeat" \
  --threads "${STM_BENCH_THREADS:-2}" --json "$here/results/segmentation.json"
python3 "$here/report_segmentation.py" "$here/results/segmentation.json" \
  "$here/paper_table1.json" "$root/docs/benchmarks-segmentation.md"
echo "wrote $here/results/segmentation.json and $root/docs/benchmarks-segmentation.md"
