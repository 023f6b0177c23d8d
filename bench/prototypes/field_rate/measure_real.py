"""Real bits per value of libstm (pystm.encode, the array alone, its own bytes from
Encoded.arrays) and SZ3 (pysz, absolute bound, better of [F,N,C] and [C,F,N]) per
array and bound, every value checked: the functions of bench/fields/bench_fields.py.
Writes real.json.  Usage: python measure_real.py"""
import json, os, sys
import numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "../../fields"))
from bench_fields import libstm, sz3
from load import load
import pystm

times, points, hexes, arrays = load()
cells = (np.full(len(hexes), 12, np.uint8),
         np.arange(0, 8 * len(hexes) + 1, 8, dtype=np.uint32), hexes.ravel())
out = {}
for name in ("S", "E", "RF", "ERROR", "U", "VELO"):
    a = arrays[name]
    rng = float(a.max() - a.min())
    for rel in (1e-3, 1e-5):
        b, secs, st = libstm(pystm, times, points, cells, name, a, rel)
        s = sz3(a, rel * rng)
        out[f"{name}@{rel:g}"] = {"libstm": 8 * b / a.size, "sz3": 8 * s / a.size,
                                  "libstm_max_error_over_bound": st.max_error / (rel * rng)}
        print(name, rel, out[f"{name}@{rel:g}"], flush=True)
json.dump(out, open(os.path.join(HERE, "real.json"), "w"), indent=1)
