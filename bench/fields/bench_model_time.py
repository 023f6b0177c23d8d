#!/usr/bin/env python3
"""The array coder's size and time on the beam, for an A/B of two pystm builds (issue
15, residual model 1): every array alone at 1e-3 and 1e-5 of its range, its bits per
value, and the median over RUNS runs of its encoding time (pystm.encode of the
positions with the array, minus the median of the positions alone) and decoding time
(every frame of the array read from a freshly opened file).  Every value is checked
against its bound.

    python bench_model_time.py SHARED_DATA_DIR OUT.json [RUNS]

Run it with each build's Python in turn (the same machine, nothing else running), and
compare the two files.  bench_fields.py gives the peers' figures."""
from __future__ import annotations

import json
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_fields import read_pvd  # noqa: E402

BOUNDS = (1e-3, 1e-5)


def main():
    if len(sys.argv) not in (3, 4):
        raise SystemExit(__doc__)
    shared, out = sys.argv[1], sys.argv[2]
    runs = int(sys.argv[3]) if len(sys.argv) == 4 else 5
    import pystm

    times, points, hexes, arrays = read_pvd(os.path.join(shared, "fields/beam/beam.pvd"))
    cells = (np.full(len(hexes), 12, np.uint8),
             np.arange(0, 8 * len(hexes) + 1, 8, dtype=np.uint32), hexes.ravel())
    base = []
    for _ in range(runs):
        t0 = time.perf_counter()
        pystm.encode(points, cells, times)
        base.append(time.perf_counter() - t0)
    base_s = statistics.median(base)
    rows = []
    for name, a in arrays.items():
        for rel in BOUNDS:
            bound = rel * float(a.max() - a.min())
            enc, dec = [], []
            for _ in range(runs):
                t0 = time.perf_counter()
                data = pystm.encode(points, cells, times, point_data={name: a},
                                    bounds={name: ("rel", rel)})
                enc.append(time.perf_counter() - t0)
                blob = bytes(data)
                r = pystm.open(blob)
                t0 = time.perf_counter()
                back = np.asarray(r.point_data[name][:]).reshape(a.shape)
                dec.append(time.perf_counter() - t0)
                err = float(np.abs(back - a).max())
                if not err <= bound:
                    raise SystemExit(f"{name} at {rel:g}: error {err:g} above {bound:g}")
            (st,) = [s for s in data.arrays if s.name == name]
            row = {"array": name, "rel": rel, "values": a.size, "bytes": st.bytes,
                   "bits_per_value": 8 * st.bytes / a.size, "max_error": err, "bound": bound,
                   "encode_s": statistics.median(enc) - base_s,
                   "decode_s": statistics.median(dec), "format": list(r.format_version)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    with open(out, "w") as f:
        json.dump({"pystm": pystm.__version__, "runs": runs, "positions_encode_s": base_s,
                   "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
