#!/usr/bin/env bash
# Runs the core benchmark single-threaded: the trajectory codec in long blocks (the
# defaults: the visual default), the same at KG 0.5 % (0.5.0's default), then the
# paper's codec in fixed blocks and in the adaptive mode, then both trajectory codec
# configurations again with the file reordered for the smallest connectivity (issue
# 18, STM_PARAM_REORDER 1), and writes bench/results/core.json, core-kg05.json,
# core-paper-fixed.json, core-adaptive.json, core-reorder.json and core-kg05-reorder.json.
# Usage: bench/run_bench_core.sh [BUILD_DIR]   (default: build)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
mkdir -p "$here/results"
export OPENBLAS_NUM_THREADS=1
"$build/bench/bench_core" --repeat 7 --json "$here/results/core.json"
"$build/bench/bench_core" --repeat 7 --target-kg 0.5 --json "$here/results/core-kg05.json"
"$build/bench/bench_core" --repeat 7 --codec paper --mode fixed \
    --json "$here/results/core-paper-fixed.json"
"$build/bench/bench_core" --repeat 7 --codec paper --mode adaptive \
    --json "$here/results/core-adaptive.json"
"$build/bench/bench_core" --repeat 7 --reorder 1 --json "$here/results/core-reorder.json"
"$build/bench/bench_core" --repeat 7 --target-kg 0.5 --reorder 1 \
    --json "$here/results/core-kg05-reorder.json"
