"""bench_paraview.py (pvpython): the ParaView side of issue #5, item 6.  Not a test.

1. Time for the STMReader proxy to update to a new time step of samba inside pvpython
   (reader.UpdatePipeline(t): the server-manager and VTK pipeline pass), cold (a frame
   of another segment than the one last decoded) and warm (another frame of the
   segment just decoded); medians over every segment x --repeats.
2. For every data set of ../shared/data: the size of the .pvd series of zlib-compressed
   .vtu files (as ParaView writes them, one per frame) against the .stm written by
   pvd2stm.py (pystm's encoder; pystm from $STM_PYSTM_PATH or the interpreter) with the
   paper's codec and adaptive segmentation (codec 1, float32) at omega 0.99 and 0.999,
   with the KG error the file records and the encode time.

Run by bench/run_bench_paraview.sh, which merges this JSON with the C++ reader timings.
"""
import argparse
import json
import os
import shutil
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "paraview_plugin", "scripts"))
import anim2pvd  # noqa: E402
import pvd2stm  # noqa: E402

from paraview.simple import Delete, LoadPlugin, OpenDataFile  # noqa: E402

DATASETS = ["samba", "horse-gallop", "bone", "robot-dance", "chicken", "cow", "vellum-cloth"]


def stats(v):
    return {"median_ms": statistics.median(v), "min_ms": min(v), "max_ms": max(v),
            "samples": len(v)}


def reader_timings(stm_path, repeats):
    reader = OpenDataFile(stm_path)
    times = [float(t) for t in reader.TimestepValues]
    seg = []
    for t in times:
        reader.UpdatePipeline(t)
        fd = reader.GetClientSideObject().GetOutputDataObject(0).GetFieldData()
        seg.append(fd.GetArray("stm_segment").GetValue(0))
    first = [f for f in range(len(times)) if f == 0 or seg[f] != seg[f - 1]]
    bounds = first + [len(times)]
    cold, warm = [], []
    for _ in range(repeats):
        for s in range(len(first)):
            prev = first[s - 1] if s > 0 else first[-1]
            reader.UpdatePipeline(times[prev])
            mid = (bounds[s] + bounds[s + 1]) // 2
            t0 = time.perf_counter()
            reader.UpdatePipeline(times[mid])
            cold.append(1000 * (time.perf_counter() - t0))
            for f in range(bounds[s], bounds[s + 1]):
                if f == mid:
                    continue
                t0 = time.perf_counter()
                reader.UpdatePipeline(times[f])
                warm.append(1000 * (time.perf_counter() - t0))
    Delete(reader)
    return {"file": os.path.basename(stm_path), "frames": len(times), "segments": len(first),
            "cold_update": stats(cold), "warm_update": stats(warm)}


def sizes(data_dir, tmp, name, omegas):
    base = os.path.join(data_dir, name, name)
    work = os.path.join(tmp, "bench_" + name)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    _, faces = anim2pvd.read_obj(base + ".obj")
    frames, times = anim2pvd.read_pc2(base + ".pc2")
    pvd = os.path.join(work, name + ".pvd")
    anim2pvd.write_series(frames, times, faces, pvd)
    row = {"name": name, "vertices": int(frames.shape[1]), "frames": int(frames.shape[0]),
           "pvd_vtu_zlib_bytes": pvd2stm.series_bytes(pvd),
           "raw_float32_bytes": int(frames.size * 4), "stm": []}
    for w in omegas:
        args = argparse.Namespace(input=pvd, output=os.path.join(work, "%s_%g.stm" % (name, w)),
                                  codec="paper", mode="adaptive", target_kg=0.5,
                                  target_motion=5.0, target_sted=0.0, max_error=0.0,
                                  max_error_rel=0.0, omega=w, quant_bits=0, block=25,
                                  groups=4, pystm=os.environ.get("STM_PYSTM_PATH"))
        t0 = time.perf_counter()
        rep = pvd2stm.encode(args)
        seconds = time.perf_counter() - t0
        row["stm"].append({"omega": w, "bytes": rep["output_bytes"],
                           "ratio_vs_pvd": row["pvd_vtu_zlib_bytes"] / rep["output_bytes"],
                           "kg_error_percent": rep["kg_error_percent"],
                           "max_error": rep["max_error"],
                           "pvd2stm_seconds": seconds})
    shutil.rmtree(work, ignore_errors=True)
    return row


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--tmp", required=True)
    p.add_argument("--samba-stm", required=True)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    LoadPlugin(a.plugin, remote=False)
    result = {"pvpython_reader": reader_timings(a.samba_stm, a.repeats), "sizes": []}
    for name in DATASETS:
        if os.path.isfile(os.path.join(a.data, name, name + ".pc2")):
            print("sizes: %s" % name, file=sys.stderr)
            result["sizes"].append(sizes(a.data, a.tmp, name, [0.99, 0.999]))
    with open(a.out, "w") as f:
        json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
