"""Candidate 7: SZ3-style multilevel interpolation instead of extrapolation.  The beam
is a structured 81 x 7 x 7 grid of points (id = i + 81 j + 567 k); each frame's grid
indices are predicted coarse to fine (strides 64 .. 1, dimension by dimension as SZ3's
interpolation predictor), a point from its two neighbours at +-s (linear) or four at
+-s, +-3s (cubic, -1 9 9 -1 / 16), one side only at the end (the left neighbour).
Modes: 'space' (every frame alone) and 'delta' (the change from the previous frame,
the first frame of each 16-frame chunk alone); per array the better.  Residuals in that
coding order, costed with the current model (base) and with contexts from the residual
of the same point in the previous frame and of the earlier components (4 levels each,
times the previous residual's 3: 48).  Lossless on the grid indices: the max error is
the grid's.  This needs the structure (a general mesh would need a coarse-to-fine
vertex hierarchy).  Usage: python interp.py [ARRAYS...]  writes interp_<arrays>.json"""
import os, sys, json
import numpy as np
from proto import grid, streams_order, code_length, prev_ctx, LOG, llround, CHUNK
HERE = os.path.dirname(os.path.abspath(__file__))
z = np.load(os.path.join(HERE, "beam.npz"))
DIMS = (7, 7, 81)   # k, j, i  (C order of the ids)


def plan(dims, cubic):
    """Coding order: a list of (targets, neighbour index matrix, weights) steps over the
    flat grid, anchors first (predicted 0)."""
    n = np.prod(dims)
    idx = np.arange(n).reshape(dims)
    L = int(np.ceil(np.log2(max(dims) - 1)))
    S = 2 ** L
    steps = []
    anchors = idx[tuple(slice(0, None, S) for _ in dims)].ravel()
    steps.append((anchors, None, None))
    s = S // 2
    while s >= 1:
        for d in range(len(dims)):
            sl = []
            for e in range(len(dims)):
                if e < d:
                    sl.append(slice(0, None, s))
                elif e == d:
                    sl.append(slice(s, None, 2 * s))
                else:
                    sl.append(slice(0, None, 2 * s))
            tg = idx[tuple(sl)]
            if tg.size == 0:
                continue
            coords = np.stack(np.unravel_index(tg.ravel(), dims), 1)
            x = coords[:, d]
            def at(off):
                c = coords.copy(); c[:, d] = x + off
                ok = (c[:, d] >= 0) & (c[:, d] < dims[d])
                c[:, d] = np.clip(c[:, d], 0, dims[d] - 1)
                return np.ravel_multi_index(c.T, dims), ok
            l1, _ = at(-s); r1, okr1 = at(s); l3, okl3 = at(-3 * s); r3, okr3 = at(3 * s)
            nbm = np.stack([l1, r1, l3, r3], 1)
            w = np.zeros((len(x), 4))
            cub = okl3 & okr3 & okr1 & cubic
            lin = okr1 & ~cub
            one = ~okr1
            w[cub] = [9 / 16, 9 / 16, -1 / 16, -1 / 16]
            w[lin] = [0.5, 0.5, 0, 0]
            w[one] = [1, 0, 0, 0]
            steps.append((tg.ravel(), nbm, w))
        s //= 2
    order = np.concatenate([t for t, _, _ in steps])
    assert len(order) == n and len(np.unique(order)) == n
    return steps, order


def predict_grid(X, steps):
    """X [..., n] integers -> predictions [..., n] (every neighbour precedes its target)."""
    P = np.zeros_like(X)
    for tg, nbm, w in steps:
        if nbm is None:
            continue
        P[..., tg] = llround((X[..., nbm] * w).sum(-1))
    return P


def residuals(G, steps, order, mode):
    """G [F, V, C] -> residuals [F, V', C] with V' in coding order."""
    F, V, C = G.shape
    X = np.transpose(G, (0, 2, 1))                     # F, C, V (id order = grid flat)
    if mode == "space":
        R = X - predict_grid(X, steps)
    else:
        prev = np.concatenate([np.zeros_like(X[:1]), X[:-1]])
        D = X - prev
        Rd = D - predict_grid(D, steps)
        Rs = X - predict_grid(X, steps)
        first = (np.arange(F) % CHUNK == 0)[:, None, None]
        R = np.where(first, Rs, Rd)
    return np.transpose(R[:, :, order], (0, 2, 1))


def q4(x):
    return np.where(x == 0, 0, np.where(x <= 1, 1, np.where(x <= 3, 2, 3)))


def bits(R, ctx):
    key, res, stream = streams_order(R)
    pc = prev_ctx(res, stream)
    if not ctx:
        zc = pc
        n = 3
    else:
        F, V, C = R.shape
        A = np.abs(R).astype(float)
        prevA = np.concatenate([np.zeros_like(A[:1]), A[:-1]]); prevA[np.arange(F) % CHUNK == 0] = 0
        cm = (np.cumsum(A, 2) - A) / np.maximum(np.arange(C), 1)
        k = q4(prevA) * 4 + q4(cm)
        zc = pc * 16 + np.transpose(k, (0, 2, 1)).ravel()[key]
        n = 48
    zc = zc.astype(np.int64)
    return code_length(res, stream, zc, zc, np.zeros_like(zc), n, n, 1, LOG)[0] / R.size


if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
    plans = {c: plan(DIMS, c) for c in (False, True)}
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            row = {"grid_max_err_over_bound": e}
            for cub in (False, True):
                for mode in ("space", "delta"):
                    R = residuals(G, *plans[cub], mode)
                    tag = f"{'cubic' if cub else 'linear'} {mode}"
                    row[tag + " base"] = bits(R, False)
                    row[tag + " ctx"] = bits(R, True)
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "interp_%s.json" % "_".join(names)), "w"), indent=1)
