"""Candidate 2b: a richer residual model on the best residuals so far (adaptive.py's
backward-adaptive choice, lam 0.9, per component, or the best array_codec.c mesh
predictor): contexts for the sign (the signs of the earlier mesh neighbours' residuals
in this frame, of the same vertex's in the previous frame and of the previous
component's: 27 contexts) and finer activity levels for the zero flag and the class
tree (6 x 6 levels x the previous residual's 3: 108 contexts).  Usage:
python ctx2.py [ARRAYS...]  writes ctx2_<arrays>.json"""
import os, sys, json
import numpy as np
from proto import grid, streams_order, code_length, prev_ctx, LOG, CHUNK
from adaptive import adaptive, mesh, z
from candidates import best_mesh, ctx_bits
HERE = os.path.dirname(os.path.abspath(__file__))


def q6(x):
    return np.digitize(x, [1e-9, 0.75, 1.75, 3.5, 7.5])


def ctx2_bits(R, sign_ctx=True, fine=True):
    F, V, C = R.shape
    A = np.abs(R).astype(float)
    Sg = np.sign(R).astype(float)
    w = (np.arange(4)[None, :] < mesh.nb_n[:, None])[None, :, :, None]
    nbm = (A[:, mesh.nb_i] * w).sum(2) / np.maximum(mesh.nb_n, 1)[None, :, None]
    nbs = np.sign((Sg[:, mesh.nb_i] * w).sum(2))
    prevA = np.concatenate([np.zeros_like(A[:1]), A[:-1]]); prevA[np.arange(F) % CHUNK == 0] = 0
    prevS = np.concatenate([np.zeros_like(Sg[:1]), Sg[:-1]]); prevS[np.arange(F) % CHUNK == 0] = 0
    cA = np.concatenate([np.zeros_like(A[..., :1]), A[..., :-1]], 2)
    cS = np.concatenate([np.zeros_like(Sg[..., :1]), Sg[..., :-1]], 2)
    other = (2 * prevA + cA * (np.arange(C) > 0)) / (2 + (np.arange(C) > 0))
    if fine:
        k = q6(nbm) * 6 + q6(other); nk = 36
    else:
        k = np.minimum(q6(nbm), 3) * 4 + np.minimum(q6(other), 3); nk = 16
    sk = (nbs + 1) * 9 + (prevS + 1) * 3 + (cS + 1)
    key, res, stream = streams_order(R)
    fl = lambda t: np.transpose(t, (0, 2, 1)).ravel()[key]
    pc = prev_ctx(res, stream)
    cx = (pc * nk + fl(k)).astype(np.int64)
    sx = fl(sk).astype(np.int64) if sign_ctx else np.zeros_like(cx)
    return code_length(res, stream, cx, cx, sx, 3 * nk, 3 * nk, 27, LOG)[0] / R.size


if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            X = G[:, mesh.order]
            row = {"grid_max_err_over_bound": e}
            for tag, R in (("mesh", best_mesh(G)[2]), ("adapt", adaptive(X, 0.9, False))):
                row[tag + " ctx"] = ctx_bits(R)
                row[tag + " ctx+sign"] = ctx2_bits(R, True, False)
                row[tag + " ctx6+sign"] = ctx2_bits(R, True, True)
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "ctx2_%s.json" % "_".join(names)), "w"), indent=1)
