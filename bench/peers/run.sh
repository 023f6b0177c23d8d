#!/usr/bin/env bash
# The peers benchmark in one command: a virtual environment with the peers and pystm,
# every data set of ../shared/data, the streaming scale test, then docs/benchmarks.md.
# Usage: bench/peers/run.sh [--smoke]   (--smoke: one small data set, cut, 1 repeat)
# OPENBLAS_NUM_THREADS=1 pins libstm's and numpy's BLAS to one thread.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
venv=${STM_BENCH_VENV:-$root/build/bench-venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q -r "$here/requirements.txt"
"$venv/bin/pip" install -q "$root"
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
if [ "${1:-}" = "--smoke" ]; then
  out=$(mktemp -d)
  "$venv/bin/python" "$here/bench_peers.py" --repeat 1 --frames 40 --out "$out/peers.json" bone
  "$venv/bin/python" "$here/report.py" "$out/peers.json" "$out/docs/benchmarks.md"
  "$venv/bin/python" "$here/scale.py" --n 60 --frames 30 --out "$out/scale.json" --path "$out/scale.stm"
  rm -rf "$out"
  exit 0
fi
"$venv/bin/python" "$here/bench_peers.py" --out "$root/bench/results/peers.json"
"$venv/bin/python" "$here/scale.py" --out "$root/bench/results/scale.json" \
  --path "$root/build/scale.stm"
"$venv/bin/python" "$here/report.py" "$root/bench/results/peers.json" \
  "$root/docs/benchmarks.md" "$root/bench/results/scale.json"
