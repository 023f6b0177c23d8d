#!/usr/bin/env python3
"""The field-data benchmark (issue 15): bits per value of every array of real solver
output, stored by libstm and by the peers at the same bound, every value verified.

    python bench_fields.py SHARED_DATA_DIR OUT.json

Reads ``fields/beam/beam.pvd`` (CalculiX, 40 steps, 3969 points, 2880 hexahedra, six
float64 point arrays) with meshio, and for every array [F, N, C]:

- exact storage: libstm (pystm.encode with the array as point data; the bytes are the
  array's own, from ``Encoded.arrays``), fpzip (lossless, precision 0), zlib level 9
  of the raw float64 bytes;
- the bounds 1e-3 and 1e-5 of the array's range (largest minus smallest value over
  every component and step), absolute: libstm (``bounds={name: ("rel", x)}``, which
  pystm resolves against the same range), SZ3 (absolute mode) and zfp (fixed
  accuracy, tolerance = the bound), each peer given both layouts, [F, N, C] and
  [C, F, N], and keeping the smaller.

Then the whole series (positions, cells, times, every array) against its zlib .pvd.

Every stored array is decoded and compared with the original: bit for bit for exact
storage, every value within the bound otherwise; a miss is an error, never a figure.
Times are not the point of this benchmark (one run each, reported for scale).
"""
from __future__ import annotations

import json
import os
import platform
import sys
import time
import xml.etree.ElementTree as ET
import zlib

import numpy as np

BOUNDS = (1e-3, 1e-5)


def read_pvd(path):
    """Times, points [F, V, 3], hexahedra [C, 8] and point arrays {name: [F, V, C]}."""
    import meshio

    root = ET.parse(path).getroot()
    steps = [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]
    folder = os.path.dirname(path)
    times, points, arrays, cells = [], [], {}, None
    for t, name in steps:
        m = meshio.read(os.path.join(folder, name))
        if cells is None:
            cells = m.cells[0].data.astype(np.uint32)
            assert len(m.cells) == 1 and m.cells[0].type == "hexahedron", m.cells
        times.append(t)
        points.append(m.points)
        for k, v in m.point_data.items():
            arrays.setdefault(k, []).append(v.reshape(len(m.points), -1))
    return (np.array(times), np.stack(points), cells,
            {k: np.stack(v) for k, v in arrays.items()})


def libstm(pystm, times, points, cells, name, a, rel):
    """Bytes of the array stored by libstm, checked by decoding it."""
    kw = {"bounds": {name: ("rel", rel)}} if rel else {}
    t0 = time.perf_counter()
    data = pystm.encode(points, cells, times, point_data={name: a}, **kw)
    secs = time.perf_counter() - t0
    (st,) = [s for s in data.arrays if s.name == name]
    back = pystm.open(bytes(data)).point_data[name][:]
    back = np.asarray(back).reshape(a.shape)
    if rel:
        bound = rel * (a.max() - a.min())
        err = float(np.abs(back - a).max())
        if not err <= bound:
            raise SystemExit(f"libstm {name} at {rel:g}: error {err:g} above {bound:g}")
        assert st.bound <= bound and st.max_error == err, (st, err)
    elif not np.array_equal(back.view(np.uint64), a.view(np.uint64)):
        raise SystemExit(f"libstm {name}: exact storage differs")
    return st.bytes, secs, st


def sz3(a, bound):
    from pysz import sz, szConfig, szErrorBoundMode

    best = None
    for arr in (np.ascontiguousarray(a), np.ascontiguousarray(np.moveaxis(a, 2, 0))):
        cfg = szConfig()
        cfg.errorBoundMode = szErrorBoundMode.ABS
        cfg.absErrorBound = float(bound)
        comp, _ = sz.compress(arr, cfg)
        out, _ = sz.decompress(comp, np.float64, arr.shape)
        err = float(np.abs(np.asarray(out).reshape(arr.shape) - arr).max())
        if not err <= bound:
            raise SystemExit(f"SZ3 misses its bound: {err:g} > {bound:g}")
        n = len(comp.tobytes())
        best = n if best is None else min(best, n)
    return best


def zfp(a, bound):
    import zfpy

    best = None
    for arr in (np.ascontiguousarray(a), np.ascontiguousarray(np.moveaxis(a, 2, 0))):
        blob = zfpy.compress_numpy(arr, tolerance=float(bound))
        err = float(np.abs(zfpy.decompress_numpy(blob) - arr).max())
        if not err <= bound:
            raise SystemExit(f"zfp misses its bound: {err:g} > {bound:g}")
        best = len(blob) if best is None else min(best, len(blob))
    return best


def fpzip_exact(a):
    import fpzip

    blob = fpzip.compress(np.ascontiguousarray(a), precision=0)
    if not np.array_equal(fpzip.decompress(blob).reshape(a.shape), a):
        raise SystemExit("fpzip is not exact")
    return len(blob)


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    shared, out = sys.argv[1], sys.argv[2]
    import pystm

    times, points, hexes, arrays = read_pvd(os.path.join(shared, "fields/beam/beam.pvd"))
    F, V = points.shape[:2]
    # VTK cells (types, offsets, connectivity): hexahedra, not 8-point polygons, so that
    # libstm sees their edges and faces as the solver's mesh has them.
    cells = (np.full(len(hexes), 12, np.uint8),
             np.arange(0, 8 * len(hexes) + 1, 8, dtype=np.uint32), hexes.ravel())
    rows = []
    for name, a in arrays.items():
        n = a.size
        rng = float(a.max() - a.min())
        row = {"array": name, "components": a.shape[2], "values": n, "range": rng,
               "exact": {}, "bounded": []}
        b, secs, st = libstm(pystm, times, points, cells, name, a, 0)
        row["exact"] = {"libstm": 8 * b / n, "libstm_encode_s": secs,
                        "fpzip": 8 * fpzip_exact(a) / n,
                        "zlib": 8 * len(zlib.compress(a.tobytes(), 9)) / n}
        for rel in BOUNDS:
            bound = rel * rng
            b, secs, st = libstm(pystm, times, points, cells, name, a, rel)
            row["bounded"].append({"rel": rel, "bound": bound, "libstm": 8 * b / n,
                                   "libstm_max_error": st.max_error,
                                   "libstm_encode_s": secs,
                                   "sz3": 8 * sz3(a, bound) / n, "zfp": 8 * zfp(a, bound) / n})
        rows.append(row)
        print(name, json.dumps(row), flush=True)
    # The whole series (positions, cells, times and every array) against its own
    # zlib-compressed .pvd of .vtu files: exact arrays, then every array bounded at 1e-3
    # and 1e-5 of its range, positions at the default (the visual default) and within 1e-5 of the
    # diagonal.
    folder = os.path.join(shared, "fields/beam")
    pvd_bytes = sum(os.path.getsize(os.path.join(folder, f)) for f in os.listdir(folder)
                    if f.endswith((".vtu", ".pvd")))
    whole = []
    for rel in (0,) + BOUNDS:
        for pos in ({}, {"max_error_rel": 1e-5}):
            kw = dict(pos)
            if rel:
                kw["bounds"] = {k: ("rel", rel) for k in arrays}
            data = pystm.encode(points, cells, times, point_data=arrays, **kw)
            whole.append({"arrays_rel": rel, "positions": pos.get("max_error_rel", "the default"),
                          "bytes": len(data), "ratio": pvd_bytes / len(data),
                          "positions_kg": data.stats.kg_percent,
                          "positions_max_error": data.stats.max_error})
            print("whole series", json.dumps(whole[-1]), flush=True)
    result = {"data": "beam", "frames": F, "points": V, "cells": len(hexes),
              "pvd_bytes": pvd_bytes, "whole": whole,
              "machine": platform.processor() or platform.machine(),
              "pystm": pystm.__version__, "rows": rows}
    with open(out, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
