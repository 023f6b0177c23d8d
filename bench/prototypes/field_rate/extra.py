"""Follow-ups on counts+mix (mixing.py): on candidates.py's cross-component residuals
(xcomp), and with 6 activity levels instead of 4 (108 contexts).
Usage: python extra.py [ARRAYS...]  writes extra_<arrays>.json"""
import os, sys, json
import numpy as np
from proto import grid, streams_order, prev_ctx, CHUNK
from adaptive import mesh, z
from candidates import best_mesh, xcomp
from ctx2 import q6
from mixing import code_length2, contexts
HERE = os.path.dirname(os.path.abspath(__file__))


def contexts6(R):
    res, stream, cx, sx, pc = contexts(R)
    F, V, C = R.shape
    A = np.abs(R).astype(float)
    w = (np.arange(4)[None, :] < mesh.nb_n[:, None])[None, :, :, None]
    nbm = (A[:, mesh.nb_i] * w).sum(2) / np.maximum(mesh.nb_n, 1)[None, :, None]
    prevA = np.concatenate([np.zeros_like(A[:1]), A[:-1]]); prevA[np.arange(F) % CHUNK == 0] = 0
    cA = np.concatenate([np.zeros_like(A[..., :1]), A[..., :-1]], 2)
    other = (2 * prevA + cA * (np.arange(C) > 0)) / (2 + (np.arange(C) > 0))
    k = q6(nbm) * 6 + q6(other)
    key = streams_order(R)[0]
    kk = np.transpose(k, (0, 2, 1)).ravel()[key]
    return res, stream, (pc * 36 + kk).astype(np.int64), sx, pc


if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "ERROR"]
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            R = best_mesh(G)[2]
            row = {"grid_max_err_over_bound": e}
            res, stream, cx, sx, pc = contexts(R)
            row["counts 64 + mix"] = code_length2(res, stream, cx, sx, pc, 48, 64, True, 0.02) / a.size
            res, stream, cx, sx, pc = contexts6(R)
            row["ctx6 counts 64 + mix"] = code_length2(res, stream, cx, sx, pc, 108, 64, True, 0.02) / a.size
            if a.shape[2] > 1:
                res, stream, cx, sx, pc = contexts(xcomp(R))
                row["xcomp counts 64 + mix"] = code_length2(res, stream, cx, sx, pc, 48, 64, True, 0.02) / a.size
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "extra_%s.json" % "_".join(names)), "w"), indent=1)
