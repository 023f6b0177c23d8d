#!/usr/bin/env bash
# ParaView plugin benchmark (issue #5, item 6; not a test): reader time-step updates on
# samba (C++ vtkSTMReader alone and the STMReader proxy in pvpython; cold and warm,
# medians) and .pvd/.vtu (zlib) versus .stm sizes for every data set of ../shared/data.
# Needs a build configured with -DSTM_BUILD_PARAVIEW=ON (scripts/bootstrap.sh does it).
# Writes bench/results/paraview.json; docs/paraview.md quotes it.
#
#   bash bench/run_bench_paraview.sh [BUILD_DIR] [DATA_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
data="${2:-$root/../shared/data}"
plugin="$build/lib/paraview-5.11/plugins/STMReader/STMReader.so"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
export OPENBLAS_NUM_THREADS=1   # stable timings (docs/benchmarks-core.md does the same)
# pvd2stm encodes with pystm: the package scripts/python_setup.sh installs.
export STM_PYSTM_PATH="${STM_PYSTM_PATH:-$root/build/venv}"

for f in "$plugin" "$build/bench/bench_paraview_reader" "$build/tools/stm"; do
  [ -e "$f" ] || { echo "missing $f: configure with -DSTM_BUILD_PARAVIEW=ON and build" >&2; exit 1; }
done

"$build/tools/stm" encode --mesh "$data/samba/samba.obj" "$data/samba/samba.pc2" \
  -o "$tmp/samba.stm" >/dev/null
"$build/bench/bench_paraview_reader" "$tmp/samba.stm" 5 > "$tmp/cxx.json"
pvpython "$root/bench/bench_paraview.py" --plugin "$plugin" --data "$data" --tmp "$tmp" \
  --samba-stm "$tmp/samba.stm" --repeats 5 --out "$tmp/pv.json"

mkdir -p "$root/bench/results"
python3 - "$tmp/cxx.json" "$tmp/pv.json" "$root/bench/results/paraview.json" <<'EOF'
import json, os, platform, subprocess, sys, datetime
cxx = json.load(open(sys.argv[1]))
pv = json.load(open(sys.argv[2]))
cxx["file"] = "samba.stm (stm encode, default parameters)"
try:
    cpu = [l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")][0]
except Exception:
    cpu = platform.processor()
pvver = subprocess.run(["pvpython", "--version"], capture_output=True, text=True).stdout.strip()
out = {
    "date": datetime.datetime.utcnow().strftime("%Y-%m-%dT%H:%M:%SZ"),
    "machine": {"cpu": cpu, "cores": os.cpu_count(), "paraview": pvver,
                "OPENBLAS_NUM_THREADS": 1},
    "method": ("Reader updates: samba encoded by `stm encode` with default parameters; each "
               "sample is one time-step update, cold = a frame in another segment than the "
               "one last decoded (inflate + reconstruct), warm = another frame of the "
               "segment just decoded; medians over every segment x 5 repeats.  "
               "cxx_reader: vtkSTMReader::UpdateTimeStep(t) in C++; pvpython_reader: "
               "STMReader proxy UpdatePipeline(t).  Sizes: every frame written as a "
               ".vtu (appended raw, zlib) plus the .pvd, against the .stm written by the "
               "plugin's writer through pvd2stm.py (paper codec, adaptive mode, float32 payload)."),
    "targets_ms": {"cold_update": 20, "warm_update": 2},
    "cxx_reader": cxx,
    "pvpython_reader": pv["pvpython_reader"],
    "sizes": pv["sizes"],
}
json.dump(out, open(sys.argv[3], "w"), indent=2)
print(json.dumps({k: out[k] for k in ("cxx_reader", "pvpython_reader")}, indent=2))
for r in out["sizes"]:
    print("%-13s pvd %10d  " % (r["name"], r["pvd_vtu_zlib_bytes"]) + "  ".join(
        "w=%g: stm %9d (x%.1f, KG %.3f%%)" % (s["omega"], s["bytes"], s["ratio_vs_pvd"],
                                             s["kg_error_percent"]) for s in r["stm"]))
EOF
