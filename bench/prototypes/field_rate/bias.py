"""Candidate 2c: residual bias correction (the signs of neighbouring residuals agree:
ctx2.py).  The residual R of the best mesh predictor is predicted again from already
coded residuals: the earlier mesh neighbours' mean residual in this frame (n), the same
vertex's residual in the previous frame (t), the previous component's at the vertex
(c); R' = R - round(w . [n, t, c]), w fitted per block and component by least squares
(3 floats, not costed) or by least absolute error (IRLS, 10 rounds; closer to what
bits favour), then the ctx+sign model of ctx2.py.  Usage: python bias.py [ARRAYS...]"""
import os, sys, json
import numpy as np
from proto import grid, llround, CHUNK
from adaptive import mesh, z
from candidates import best_mesh
from ctx2 import ctx2_bits
HERE = os.path.dirname(os.path.abspath(__file__))


def features(R):
    F, V, C = R.shape
    Rf = R.astype(float)
    w = (np.arange(4)[None, :] < mesh.nb_n[:, None])[None, :, :, None]
    n = (Rf[:, mesh.nb_i] * w).sum(2) / np.maximum(mesh.nb_n, 1)[None, :, None]
    t = np.concatenate([np.zeros_like(Rf[:1]), Rf[:-1]]); t[np.arange(F) % CHUNK == 0] = 0
    c = np.concatenate([np.zeros_like(Rf[..., :1]), Rf[..., :-1]], 2)
    return n, t, c


def correct(R, l1, which=(0, 1, 2)):
    F, V, C = R.shape
    feats = features(R)
    out = R.copy()
    for k in range(C):
        A = np.stack([feats[j][..., k].ravel() for j in which if not (j == 2 and k == 0)], 1)
        y = R[..., k].ravel().astype(float)
        wts = np.ones_like(y)
        for it in range(10 if l1 else 1):
            sw = np.sqrt(wts)
            coef = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)[0]
            wts = 1 / np.maximum(np.abs(y - A @ coef), 0.5)
        out[..., k] = R[..., k] - llround(A @ coef).reshape(F, V)
    return out


if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            R = best_mesh(G)[2]
            row = {"grid_max_err_over_bound": e, "mesh ctx+sign": ctx2_bits(R, True, False)}
            row["bias L2 ctx+sign"] = ctx2_bits(correct(R, False), True, False)
            row["bias L1 ctx+sign"] = ctx2_bits(correct(R, True), True, False)
            row["bias L1 (n only) ctx+sign"] = ctx2_bits(correct(R, True, (0,)), True, False)
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "bias_%s.json" % "_".join(names)), "w"), indent=1)
