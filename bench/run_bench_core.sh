#!/usr/bin/env bash
# Runs the core benchmark single-threaded, fixed blocks then the adaptive mode, and
# writes bench/results/core.json and core-adaptive.json.
# Usage: bench/run_bench_core.sh [BUILD_DIR]   (default: build)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
mkdir -p "$here/results"
OPENBLAS_NUM_THREADS=1 "$build/bench/bench_core" --repeat 7 --json "$here/results/core.json"
OPENBLAS_NUM_THREADS=1 "$build/bench/bench_core" --repeat 7 --mode adaptive \
    --json "$here/results/core-adaptive.json"
