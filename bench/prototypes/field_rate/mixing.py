"""Candidate 2d: the coder's probability estimate itself.  Same binarisation and ctx+sign
contexts as ctx2.py, but (a) state-counting adaptation: a context moves 1/(n + 1.5) of
the way towards each bit after its n-th bit, never less than 1/LIMIT (instead of a
fixed 1/32), and (b) that, plus a logistic mix of two such models (the ctx+sign context
and the current 3-context model) with online-learned weights per decision kind (as in
context-mixing coders; lpaq-style stretch/squash, learning rate 0.02).
Usage: python mixing.py [ARRAYS...]  writes mixing_<arrays>.json"""
import os, sys, json
import numpy as np
import numba as nb
from proto import grid, streams_order, prev_ctx, CHUNK
from adaptive import adaptive, mesh, z
from candidates import best_mesh
from ctx2 import ctx2_bits, q6
HERE = os.path.dirname(os.path.abspath(__file__))


@nb.njit(cache=True)
def _bit(p, n, i, bit, limit):
    q = p[i]
    c = -np.log2(q if bit == 0 else 1.0 - q)
    rate = 1.0 / (n[i] + 1.5)
    if rate < 1.0 / limit:
        rate = 1.0 / limit
    q += ((1.0 if bit == 0 else 0.0) - q) * rate
    p[i] = min(max(q, 1.0 / 4096), 1 - 1.0 / 4096)
    n[i] += 1
    return c


@nb.njit(cache=True)
def _mixbit(pa, na, ia, pb, nb_, ib, w, kind, bit, limit, lr):
    qa = min(max(pa[ia], 1e-4), 1 - 1e-4); qb = min(max(pb[ib], 1e-4), 1 - 1e-4)
    sa = np.log(qa / (1 - qa)); sb = np.log(qb / (1 - qb))
    t = w[kind, 0] * sa + w[kind, 1] * sb
    q = 1.0 / (1.0 + np.exp(-t))
    q = min(max(q, 1.0 / 4096), 1 - 1.0 / 4096)
    y = 1.0 if bit == 0 else 0.0
    c = -np.log2(q if bit == 0 else 1.0 - q)
    err = y - q
    w[kind, 0] += lr * err * sa; w[kind, 1] += lr * err * sb
    _bit(pa, na, ia, bit, limit); _bit(pb, nb_, ib, bit, limit)
    return c


@nb.njit(cache=True)
def code_length2(res, stream, cx, sx, px, ncx, limit, mix, lr):
    """cx: main context (zero flag and class tree), sx: sign context, px: second model's
    context (the current model's 3) for the mix."""
    n = res.shape[0]
    NZ = 64 + 2
    pa = np.full((ncx, NZ), 0.5); na = np.zeros((ncx, NZ))
    pb = np.full((3, NZ), 0.5); nbb = np.zeros((3, NZ))
    ps = np.full(27, 0.5); ns = np.zeros(27)
    pm = np.full((64, 3), 0.5); nm = np.zeros((64, 3))
    w = np.full((NZ, 2), 0.3)
    cur = -1
    tot = 0.0
    for i in range(n):
        if stream[i] != cur:
            cur = stream[i]
            pa[:, :] = 0.5; na[:, :] = 0; pb[:, :] = 0.5; nbb[:, :] = 0
            ps[:] = 0.5; ns[:] = 0; pm[:, :] = 0.5; nm[:, :] = 0; w[:, :] = 0.3
        r = res[i]
        a = cx[i]; b = px[i]
        bit = 0 if r == 0 else 1
        if mix:
            tot += _mixbit(pa[a], na[a], 0, pb[b], nbb[b], 0, w, 0, bit, limit, lr)
        else:
            tot += _bit(pa[a], na[a], 0, bit, limit)
        if r == 0:
            continue
        mag = -r if r < 0 else r
        tot += _bit(ps, ns, sx[i], 1 if r < 0 else 0, limit)
        cls = 0
        t = mag
        while t > 1:
            t >>= 1
            cls += 1
        node = 1
        for k in range(5, -1, -1):
            bt = (cls >> k) & 1
            if mix:
                tot += _mixbit(pa[a], na[a], 1 + node, pb[b], nbb[b], 1 + node, w, 1 + node, bt, limit, lr)
            else:
                tot += _bit(pa[a], na[a], 1 + node, bt, limit)
            node = 2 * node + bt
        if cls >= 1:
            b1 = (mag >> (cls - 1)) & 1
            tot += _bit(pm[cls], nm[cls], 0, b1, limit)
            if cls >= 2:
                tot += _bit(pm[cls], nm[cls], 1 + b1, (mag >> (cls - 2)) & 1, limit)
                tot += cls - 2
    return tot


def contexts(R):
    from proto import CHUNK
    F, V, C = R.shape
    A = np.abs(R).astype(float); Sg = np.sign(R).astype(float)
    w = (np.arange(4)[None, :] < mesh.nb_n[:, None])[None, :, :, None]
    nbm = (A[:, mesh.nb_i] * w).sum(2) / np.maximum(mesh.nb_n, 1)[None, :, None]
    nbs = np.sign((Sg[:, mesh.nb_i] * w).sum(2))
    prevA = np.concatenate([np.zeros_like(A[:1]), A[:-1]]); prevA[np.arange(F) % CHUNK == 0] = 0
    prevS = np.concatenate([np.zeros_like(Sg[:1]), Sg[:-1]]); prevS[np.arange(F) % CHUNK == 0] = 0
    cA = np.concatenate([np.zeros_like(A[..., :1]), A[..., :-1]], 2)
    cS = np.concatenate([np.zeros_like(Sg[..., :1]), Sg[..., :-1]], 2)
    other = (2 * prevA + cA * (np.arange(C) > 0)) / (2 + (np.arange(C) > 0))
    k = np.minimum(q6(nbm), 3) * 4 + np.minimum(q6(other), 3)
    sk = (nbs + 1) * 9 + (prevS + 1) * 3 + (cS + 1)
    key, res, stream = streams_order(R)
    fl = lambda t: np.transpose(t, (0, 2, 1)).ravel()[key]
    pc = prev_ctx(res, stream)
    return res, stream, (pc * 16 + fl(k)).astype(np.int64), fl(sk).astype(np.int64), pc


if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            R = adaptive(G[:, mesh.order], 0.9, False) if name == "RF" else best_mesh(G)[2]
            res, stream, cx, sx, pc = contexts(R)
            row = {"grid_max_err_over_bound": e, "ctx+sign (shift 5)": ctx2_bits(R, True, False)}
            for lim in (64, 256, 1024):
                row[f"counts limit {lim}"] = code_length2(res, stream, cx, sx, pc, 48, lim, False, 0.0) / a.size
            for lim in (64, 256, 1024):
                row[f"counts {lim} + mix"] = code_length2(res, stream, cx, sx, pc, 48, lim, True, 0.02) / a.size
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "mixing_%s.json" % "_".join(names)), "w"), indent=1)
