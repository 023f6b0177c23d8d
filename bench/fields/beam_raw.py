#!/usr/bin/env python3
"""The beam (../shared/data/fields/beam) as one raw little-endian file for
bench/bench_arrays.c, which has no VTK reader:

    "STMBEAM1", u32 frames F, u32 points V, u32 hexahedra H, u32 arrays A,
    f64 times[F], f64 points[F][V][3], u32 hexahedra[H][8] (VTK order),
    then per array: u32 name length, the name, u32 components C, f64 values[F][V][C].

    python beam_raw.py SHARED_DATA_DIR OUT.raw"""
from __future__ import annotations

import os
import struct
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_fields import read_pvd  # noqa: E402


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    times, points, hexes, arrays = read_pvd(os.path.join(sys.argv[1], "fields/beam/beam.pvd"))
    with open(sys.argv[2], "wb") as f:
        f.write(b"STMBEAM1")
        f.write(struct.pack("<4I", len(times), points.shape[1], len(hexes), len(arrays)))
        f.write(np.ascontiguousarray(times, "<f8").tobytes())
        f.write(np.ascontiguousarray(points, "<f8").tobytes())
        f.write(np.ascontiguousarray(hexes, "<u4").tobytes())
        for name, a in arrays.items():
            f.write(struct.pack("<I", len(name.encode())) + name.encode())
            f.write(struct.pack("<I", a.shape[2]))
            f.write(np.ascontiguousarray(a, "<f8").tobytes())


if __name__ == "__main__":
    main()
