#!/usr/bin/env bash
# The reader under MPI (issue 16, item 5; not a test): two files, each read by 1, 2 and
# 4 ranks of pvbatch (mpiexec --oversubscribe: this machine has 2 cores, so 4 ranks
# share them); per rank the time to update one time step, the bytes read, the peak
# memory and the vertex groups decoded and skipped:
#  - a 1M-vertex, 200-step .stm (the scale run's waving sheet, bench/peers/scale.py
#    --keep, KG 0.5 %: one vertex group per segment);
#  - samba split twice 1-to-4 (bench/playback/subdivide.py: 159506 vertices, 175
#    frames) at the visual default: 16 groups, so a rank's piece decodes a few;
#  - the same sheet as a partitioned dataset (.pstm, 4 parts), written from the .stm by
#    the plugin's writer under mpiexec -n 4 pvbatch at KG 0.5 % (bench/mpi_write_parts.py;
#    its time is reported): a rank opens only its parts.
# Writes bench/results/mpi.json; docs/paraview.md quotes it.
#   bash bench/run_bench_mpi.sh [BUILD_DIR] [DATA_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
data="${2:-$root/../shared/data}"
plugin="$build/lib/paraview-5.11/plugins/STMReader/STMReader.so"
sheet="$build/mpi_bench.stm"
samba="$build/mpi_bench_samba160k.stm"
export OPENBLAS_NUM_THREADS=1
[ -f "$sheet" ] || "$build/venv/bin/python" "$root/bench/peers/scale.py" --keep \
    --out "$build/mpi_bench_scale.json" --path "$sheet" > /dev/null
if [ ! -f "$samba" ]; then
  "$build/venv/bin/python" "$root/bench/playback/subdivide.py" "$data" samba 2 \
      "$build/samba160k" > /dev/null
  "$build/tools/stm" encode --quiet --threads 2 --mesh "$build/samba160k.obj" \
      "$build/samba160k.pc2" -o "$samba" > /dev/null
  rm -f "$build/samba160k.pc2" "$build/samba160k.obj"
fi
as_root=()
[ "$(id -u)" != 0 ] || as_root=(--allow-run-as-root)
parts="$build/mpi_bench_parts.pstm"
if [ ! -f "$parts" ]; then
  mpiexec "${as_root[@]}" --oversubscribe -n 4 pvbatch "$root/bench/mpi_write_parts.py" \
      --plugin "$plugin" --file "$sheet" --out "$parts" --props "TargetKG=0.5" \
      --report "$build/mpi_bench_parts_write.json"
fi
runs=()
for file in "$sheet" "$samba" "$parts"; do
  for n in 1 2 4; do
    out="$build/mpi_bench_$(basename "${file%.*}")_$n.json"
    mpiexec "${as_root[@]}" --oversubscribe -n "$n" pvbatch --symmetric \
        "$root/bench/bench_mpi.py" --plugin "$plugin" --file "$file" --out "$out"
    runs+=("$out")
  done
done
python3 - "$root/bench/results/mpi.json" "${runs[@]}" <<'PY'
import json, sys
import os
runs = [json.load(open(p)) for p in sys.argv[2:]]
out = {"runs": runs}
write = os.path.join(os.path.dirname(sys.argv[2]), "mpi_bench_parts_write.json")
if os.path.exists(write):
    out["parts_write"] = json.load(open(write))
    print("parts written by %d ranks in %.1f s: %s" % (out["parts_write"]["ranks"],
          out["parts_write"]["seconds"], out["parts_write"]["index"]))
json.dump(out, open(sys.argv[1], "w"), indent=1)
for r in runs:
    for x in r["per_rank"]:
        print("%s, %d ranks, rank %d: %d cells, %d points, update median %.3f s (max %.3f, "
              "first %.3f), read %.1f MB, peak %.0f MB, groups %d decoded, %d skipped"
              % (r["file"].rsplit("/", 1)[-1], r["ranks"], x["rank"], x["cells"],
                 x["points"], x["update_median_s"], x["update_max_s"], x["first_update_s"],
                 x["bytes_read"] / 1e6, x["peak_rss_bytes"] / 1e6, x["groups_decoded"],
                 x["groups_skipped"]))
PY
