#!/usr/bin/env python3
"""Streaming encode of a large generated animation: throughput and peak memory.

A sheet of N x N vertices (default 1000 x 1000 = 1,000,000) with a travelling wave and
a slow drift, FRAMES frames (default 200; 2.4 GB of float32), is generated one frame at
a time and pushed into pystm.Encoder, so that the whole input never exists in memory.
Reports the encode time (generation timed apart), throughput in MB/s of float32 input,
the process's peak resident memory, and a KG spot check on a few decoded frames.
Usage: scale.py [--n N] [--frames F] [--out JSON] [--path OUT.stm] [--keep]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import numpy as np
import pystm


def grid_faces(n):
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="xy")
    v = (j * n + i).ravel().astype(np.uint32)
    a = np.stack([v, v + 1, v + n + 1], axis=1)
    b = np.stack([v, v + n + 1, v + n], axis=1)
    return np.concatenate([a, b]).astype(np.uint32)


def frame(n, t, xy):
    x, y = xy
    z = 0.05 * np.sin(6.0 * x - 0.15 * t) * np.cos(4.0 * y + 0.1 * t)
    out = np.empty((n * n, 3), dtype=np.float32)
    out[:, 0] = x + 0.002 * t
    out[:, 1] = y
    out[:, 2] = z
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--mode", type=int, default=2)
    ap.add_argument("--codec", type=int, default=3)
    ap.add_argument("--target-kg", type=float, default=0.5)
    ap.add_argument("--omega", type=float, default=0.999)  # codec 1 only
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "results",
                                                  "scale.json"))
    ap.add_argument("--path", default="scale.stm")
    ap.add_argument("--keep", action="store_true", help="keep the .stm (bench/run_bench_mpi.sh)")
    args = ap.parse_args()
    n, F = args.n, args.frames
    g = np.linspace(0.0, 1.0, n)
    x, y = np.meshgrid(g, g, indexing="xy")
    xy = (x.ravel(), y.ravel())
    faces = grid_faces(n)
    gen = enc = 0.0
    params = dict(mode=args.mode, codec=args.codec)
    params.update(target_kg=args.target_kg) if args.codec == 3 else params.update(omega=args.omega)
    with pystm.Encoder(args.path, faces, **params) as e:
        for t in range(F):
            t0 = time.perf_counter()
            f = frame(n, t, xy)
            t1 = time.perf_counter()
            e.push(f)
            t2 = time.perf_counter()
            gen += t1 - t0
            enc += t2 - t1
        t0 = time.perf_counter()
    enc += time.perf_counter() - t0  # finish (the last segments) at context exit
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    size = os.path.getsize(args.path)
    sample = [0, F // 2, F - 1]
    with pystm.open(args.path) as r:
        dec = np.stack([r[t] for t in sample])
    ref = np.stack([frame(n, t, xy) for t in sample])
    kg = pystm.metrics.kg_error(ref, dec)
    input_bytes = 12 * n * n * F
    res = {"vertices": n * n, "frames": F, "params": params,
           "input_bytes": input_bytes, "output_bytes": size, "bpvf": 8.0 * size / (n * n * F),
           "encode_s": enc, "generate_s": gen, "throughput_mb_s": input_bytes / 1e6 / enc,
           "peak_rss_bytes": peak, "kg_sample": kg, "sample_frames": sample}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(res, f, indent=1)
    if not args.keep:
        os.remove(args.path)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
