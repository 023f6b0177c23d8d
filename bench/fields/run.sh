#!/usr/bin/env bash
# The field-data benchmark (issue 15) in one command: the peers' virtual environment
# (bench/peers/requirements.txt, with meshio to read the .vtu series) and pystm, the
# beam of ../shared/data/fields, then docs/benchmarks.md re-rendered with its fields
# section (bench/peers/report.py reads bench/results/fields.json), and the RMS target
# against bounds (bench_rms.py: bench/results/fields_rms.json, quoted in docs/fields.md).
# Usage: bench/fields/run.sh [SHARED_DATA_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
data=${1:-$root/../shared/data}
venv=${STM_BENCH_VENV:-$root/build/bench-venv}
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q -r "$root/bench/peers/requirements.txt"
"$venv/bin/pip" install -q "$root"
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
"$venv/bin/python" "$here/bench_fields.py" "$data" "$root/bench/results/fields.json"
# A target RMS error against the best bound for the same RMS (docs/fields.md).
"$venv/bin/python" "$here/bench_rms.py" "$data" "$root/bench/results/fields_rms.json"
"$venv/bin/python" "$root/bench/peers/report.py" "$root/bench/results/peers.json" \
  "$root/docs/benchmarks.md" "$root/bench/results/scale.json"
