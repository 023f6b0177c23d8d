#!/usr/bin/env python3
"""Rate, distortion and speed of libstm against its peers, on the same data, same run.

For every data set of ../shared/data and every codec of methods.py, a parameter sweep
gives points (bpvf, KG, STED, max error / bbox diagonal, encode and decode MB/s).  Each
point is measured on the codec's decoded output:

- KG with libstm's C metric (pystm.metrics.kg_error), cross-checked against the
  independent numpy implementation below (they must agree to 1e-6 relative, else the
  run stops);
- STED with libstm's C metric (the Vasa & Skala defaults, a fraction);
- max error = the largest absolute coordinate error / the bbox diagonal of the
  animation;
- bpvf = 8 * position bytes / (V * F), connectivity left out for every codec
  (libstm's is reported separately as its whole-file rate);
- encode / decode MB/s of float32 positions (12 V F bytes), the median of REPEAT runs,
  with OpenBLAS (and numpy's BLAS) pinned to one thread by the run script.

Usage: bench_peers.py [--data DIR] [--out JSON] [--repeat N] [--frames N] [NAME ...]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import methods  # noqa: E402
import pystm  # noqa: E402

DATASETS = ["bone", "chicken", "cow", "horse-gallop", "robot-dance", "samba", "vellum-cloth"]
KG_TARGETS = [1.0, 0.5, 0.1]
KG_STOP = 0.03  # a sweep stops once a point is this far past the finest target


def kg_numpy(ref: np.ndarray, dec: np.ndarray) -> float:
    """KG error (Karni & Gotsman), ../shared/METRICS.md: 100 ||A - A'|| / ||A - E(A)||
    with E(A) the per-frame, per-axis centroid.  Independent of libstm's C code."""
    a = ref.astype(np.float64)
    b = dec.astype(np.float64)
    centre = a.mean(axis=1, keepdims=True)
    return 100.0 * float(np.linalg.norm(a - b) / np.linalg.norm(a - centre))


def load(data_dir: str, name: str, max_frames: int | None):
    base = os.path.join(data_dir, name, name)
    _, faces = pystm.formats.read_obj(base + ".obj")
    frames, _ = pystm.formats.read_pc2(base + ".pc2")
    frames = np.ascontiguousarray(frames, dtype=np.float32)
    if max_frames:
        frames = frames[:max_frames].copy()
    return frames, np.ascontiguousarray(faces, dtype=np.uint32)


def timed(fn, repeat: int):
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return result, statistics.median(times)


def measure(codec, frames, faces, params, repeat, diag):
    F, V = frames.shape[0], frames.shape[1]
    mb = 12.0 * V * F / 1e6
    blob, t_enc = timed(lambda: codec.encode(frames, faces, **params), repeat)
    out, t_dec = timed(lambda: codec.decode(blob, frames.shape, faces, **params), repeat)
    out = np.ascontiguousarray(out, dtype=np.float32)
    if out.shape != frames.shape:
        raise RuntimeError(f"{codec.name}: decoded shape {out.shape} != {frames.shape}")
    kg_c = pystm.metrics.kg_error(frames, out)
    kg_n = kg_numpy(frames, out)
    if abs(kg_c - kg_n) > 1e-6 * max(abs(kg_n), 1e-300) and abs(kg_c - kg_n) > 1e-12:
        raise RuntimeError(f"{codec.name}: KG of libstm {kg_c!r} and numpy {kg_n!r} disagree")
    sted = pystm.metrics.sted(frames, out, faces)
    normals = pystm.metrics.normal_error(frames, out, faces)
    max_abs = float(np.max(np.abs(out.astype(np.float64) - frames.astype(np.float64))))
    pos = codec.position_bytes(blob)
    return {
        "bytes": len(blob),
        "position_bytes": pos,
        "bpvf": 8.0 * pos / (V * F),
        "bpvf_whole": 8.0 * len(blob) / (V * F),
        "kg": kg_c,
        "kg_numpy": kg_n,
        "sted": float(sted[0] if isinstance(sted, (tuple, list)) else sted),
        "normal_mean_deg": float(normals.mean),
        "normal_p95_deg": float(normals.p95),
        "max_error_rel": max_abs / diag,
        "encode_mb_s": mb / t_enc,
        "decode_mb_s": mb / t_dec,
        "encode_s": t_enc,
        "decode_s": t_dec,
    }


def run_dataset(data_dir, name, repeat, max_frames, log):
    frames, faces = load(data_dir, name, max_frames)
    F, V = frames.shape[0], frames.shape[1]
    diag = methods.bbox_diagonal(frames)
    result = {"name": name, "vertices": V, "frames": F, "triangles": int(faces.shape[0]),
              "bbox_diagonal": diag, "codecs": []}
    for codec in methods.libstm_codecs() + methods.peer_codecs():
        entry = {"name": codec.name, "family": codec.family, "points": []}
        for label, params in codec.sweep(frames):
            try:
                p = measure(codec, frames, faces, params, repeat, diag)
            except Exception as e:  # a peer that fails at a setting is reported, not hidden
                entry.setdefault("failures", []).append({"params": label, "error": str(e)})
                log(f"  {codec.name} [{label}]: FAILED {e}")
                if "disagree" in str(e):
                    raise
                continue
            p["params"] = label
            entry["points"].append(p)
            log(f"  {name:13s} {codec.name:45s} {label:28s} bpvf {p['bpvf']:8.3f} "
                f"KG {p['kg']:9.4f} STED {p['sted']:.5f} normals {p['normal_mean_deg']:.2f}/"
                f"{p['normal_p95_deg']:.2f} maxrel {p['max_error_rel']:.2e} "
                f"enc {p['encode_mb_s']:7.1f} dec {p['decode_mb_s']:7.1f} MB/s")
            if p["kg"] < KG_STOP:
                break
        result["codecs"].append(entry)
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.path.join(HERE, "..", "..", "..", "shared", "data"))
    ap.add_argument("--out", default=os.path.join(HERE, "..", "results", "peers.json"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--frames", type=int, default=0, help="cut every sequence (smoke runs)")
    ap.add_argument("names", nargs="*")
    args = ap.parse_args()
    names = args.names or DATASETS
    t0 = time.perf_counter()
    runs = []
    for name in names:
        print(f"== {name}", flush=True)
        runs.append(run_dataset(args.data, name, max(1, args.repeat), args.frames or None,
                                lambda s: print(s, flush=True)))
    cpu = ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f
                       if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    out = {
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "libstm_version": pystm.__version__,
        "machine": {"cpus": os.cpu_count(), "cpu": cpu, "python": platform.python_version(),
                    "numpy": np.__version__,
                    "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")},
        "repeat": args.repeat,
        "frames_cut": args.frames,
        "kg_targets": KG_TARGETS,
        "seconds": time.perf_counter() - t0,
        # What the run shared the machine with, if the one who ran it says so
        # (STM_BENCH_NOTE): the report prints it under the date.
        "note": os.environ.get("STM_BENCH_NOTE", ""),
        "datasets": runs,
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(out, f, indent=1)
    print(f"wrote {args.out} ({out['seconds']:.0f} s)")


if __name__ == "__main__":
    main()
