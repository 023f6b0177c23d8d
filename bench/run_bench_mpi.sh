#!/usr/bin/env bash
# The reader under MPI (issue 16, item 5; not a test): a 1M-vertex, 200-step .stm (the
# scale run's waving sheet, bench/peers/scale.py --keep), read by 1, 2 and 4 ranks of
# pvbatch (mpiexec --oversubscribe: this machine has 2 cores, so 4 ranks share them);
# per rank the time to update one time step, the bytes read and the peak memory.
# Writes bench/results/mpi.json; docs/paraview.md quotes it.
#   bash bench/run_bench_mpi.sh [BUILD_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
plugin="$build/lib/paraview-5.11/plugins/STMReader/STMReader.so"
file="$build/mpi_bench.stm"
export OPENBLAS_NUM_THREADS=1
[ -f "$file" ] || "$build/venv/bin/python" "$root/bench/peers/scale.py" --keep \
    --out "$build/mpi_bench_scale.json" --path "$file" > /dev/null
as_root=()
[ "$(id -u)" != 0 ] || as_root=(--allow-run-as-root)
runs=()
for n in 1 2 4; do
  out="$build/mpi_bench_$n.json"
  mpiexec "${as_root[@]}" --oversubscribe -n "$n" pvbatch --symmetric \
      "$root/bench/bench_mpi.py" --plugin "$plugin" --file "$file" --out "$out"
  runs+=("$out")
done
python3 - "$root/bench/results/mpi.json" "${runs[@]}" <<'PY'
import json, sys
runs = [json.load(open(p)) for p in sys.argv[2:]]
json.dump({"runs": runs}, open(sys.argv[1], "w"), indent=1)
for r in runs:
    for x in r["per_rank"]:
        print("%d ranks, rank %d: %d cells, %d points, update median %.3f s (max %.3f, first "
              "%.3f), read %.1f MB, peak %.0f MB" % (r["ranks"], x["rank"], x["cells"],
              x["points"], x["update_median_s"], x["update_max_s"], x["first_update_s"],
              x["bytes_read"] / 1e6, x["peak_rss_bytes"] / 1e6))
PY
