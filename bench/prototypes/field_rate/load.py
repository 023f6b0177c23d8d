"""Loads the beam (40 steps) as bench/fields/bench_fields.py does and caches it as
beam.npz (not committed): times, points [F,V,3], hexes [C,8], and every point array
[F,V,C].  Usage: python load.py SHARED_DATA_DIR"""
import os, sys
import numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
CACHE = os.path.join(HERE, "beam.npz")


def load(shared="/work/shared/data"):
    if os.path.exists(CACHE):
        z = np.load(CACHE)
        arrays = {k[2:]: z[k] for k in z.files if k.startswith("a_")}
        return z["times"], z["points"], z["hexes"], arrays
    sys.path.insert(0, os.path.join(HERE, "../../fields"))
    from bench_fields import read_pvd
    times, points, hexes, arrays = read_pvd(os.path.join(shared, "fields/beam/beam.pvd"))
    np.savez(CACHE, times=times, points=points, hexes=hexes,
             **{"a_" + k: v for k, v in arrays.items()})
    return times, points, hexes, arrays


if __name__ == "__main__":
    t, p, h, a = load(*sys.argv[1:])
    print(p.shape, h.shape, {k: v.shape for k, v in a.items()})
