"""Temporal predictors beyond the previous frame, costed with the current residual
model (proto.baseline_bits), every array and bound, in position (mesh) order:
  mesh      : best of array_codec.c's mesh predictors (4..7)
  T2        : 2 prev - prev2 (within a 16-frame chunk; falls back to prev, then to
              the spatial solid/parallelogram prediction)
  T2+mesh   : 2 prev - prev2 + the spatial prediction of the second difference
  scale+mesh: lambda_f,c * prev + spatial prediction of (X - lambda prev), lambda the
              least-squares scale per frame and component (one float each, not costed)
Usage: python explore_time.py [ARRAYS...]"""
import os, sys, json
import numpy as np
from proto import grid, Mesh, predict, spatial, streams_order, baseline_bits, llround, CHUNK
HERE = os.path.dirname(os.path.abspath(__file__))
z = np.load(os.path.join(HERE, "beam.npz"))
mesh = Mesh(z["hexes"], z["points"].shape[1])


def bits(R):
    _, res, stream = streams_order(R)
    return baseline_bits(res, stream)[0] / R.size


def temporal(X, kind):
    F = X.shape[0]
    fi = np.arange(F) % CHUNK
    sp, has = spatial(mesh, X, True)
    sp = np.where(has[None, :, None], sp, 0)
    prev = np.concatenate([np.zeros_like(X[:1]), X[:-1]])
    prev2 = np.concatenate([np.zeros_like(X[:2]), X[:-2]])
    D1 = X - prev
    d1, _ = spatial(mesh, D1, True)
    lor1 = prev + np.where(has[None, :, None], d1, 0)
    P = np.where((fi >= 1)[:, None, None], lor1, sp)
    if kind == "T2":
        P = np.where((fi >= 2)[:, None, None], 2 * prev - prev2, P)
    elif kind == "T2+mesh":
        D2 = X - 2 * prev + prev2
        d2, _ = spatial(mesh, D2, True)
        P = np.where((fi >= 2)[:, None, None], 2 * prev - prev2 + np.where(has[None, :, None], d2, 0), P)
    elif kind == "scale+mesh":
        num = (X * prev).sum(1, keepdims=True).astype(float)
        den = np.maximum((prev * prev).sum(1, keepdims=True).astype(float), 1)
        lam = num / den
        base = llround(lam * prev)
        Ds = X - base
        ds, _ = spatial(mesh, Ds, True)
        P = np.where((fi >= 1)[:, None, None], base + np.where(has[None, :, None], ds, 0), sp)
    return X - P


out = {}
for name in sys.argv[1:] or ["S", "E", "RF", "ERROR"]:
    a = z["a_" + name]
    for rel in (1e-3, 1e-5):
        G, step, bound, e = grid(a, rel)
        best = min(bits(np.subtract(*predict(G, mesh, p))) for p in range(4, 8))
        X = G[:, mesh.order]
        row = {"mesh": best}
        for k in ("T2", "T2+mesh", "scale+mesh"):
            row[k] = bits(temporal(X, k))
        out[f"{name}@{rel:g}"] = row
        print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
json.dump(out, open(os.path.join(HERE, "explore_time.json"), "w"), indent=1)
