"""Candidate 8: a least-squares blend of adaptive.py's 21 candidate predictions, weights
fitted per array block and component (21 floats each in the block's header, not
costed: 6 x 21 x 4 bytes = 0.004 bits per value for S), separately for the chunks'
first frames (spatial candidates only); plus the blend's residual with the 48-context
model.  Weights fitted knowing the block (an encoder can: it has every value), so this
is achievable.  Usage: python lsblend.py [ARRAYS...] writes lsblend_<arrays>.json"""
import os, sys, json
import numpy as np
from proto import grid, llround, CHUNK
from adaptive import candidates_of, mesh, z
from candidates import ctx_bits, base_bits
HERE = os.path.dirname(os.path.abspath(__file__))


def blend(X):
    cand, valid = candidates_of(X)
    K, F, V, C = cand.shape
    P = np.empty_like(X)
    first = np.arange(F) % CHUNK == 0
    for c in range(C):
        for sel, ks in ((first, np.where(valid[:, 0])[0]), (~first, np.arange(K))):
            Y = (X[sel, :, c] - cand[0][sel, :, c]).ravel().astype(float)
            A = np.stack([(cand[k][sel, :, c] - cand[0][sel, :, c]).ravel() for k in ks[1:]], 1).astype(float)
            w = np.linalg.lstsq(A, Y, rcond=None)[0] if A.shape[1] else np.zeros(0)
            P[sel, :, c] = cand[0][sel, :, c] + llround(A @ w).reshape(-1, V)
    return X - P


if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            R = blend(G[:, mesh.order])
            row = {"grid_max_err_over_bound": e, "lsblend base": base_bits(R), "lsblend ctx": ctx_bits(R)}
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "lsblend_%s.json" % "_".join(names)), "w"), indent=1)
