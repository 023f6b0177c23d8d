"""Numpy/numba model of libstm's bounded array coder (libstm/src/fields/array_codec.c)
and the building blocks of the candidates: the grid, the mesh order, the eight
predictors, and the adaptive binary coder's code length (12-bit probabilities moving
1/32 towards each bit, as coding/range_coder.h; sum of -log2 of the probability each
bit is coded with, raw bits at 1 bit each)."""
import numpy as np
import numba as nb

CHUNK = 16
HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
             (0, 4), (1, 5), (2, 6), (3, 7)]
HEX_FACES = [(0, 4, 7, 3), (1, 2, 6, 5), (0, 1, 5, 4), (3, 7, 6, 2), (0, 3, 2, 1), (4, 5, 6, 7)]
XYZ = [0, 1, 3, 2, 4, 5, 7, 6]


def grid(a, rel):
    """Grid indices of a [F,V,C] at bound rel*range (step just under 2*bound, llround),
    the step, the bound, and the largest error of g*step over the bound (checked)."""
    bound = rel * float(a.max() - a.min())
    step = 2.0 * bound * (1.0 - 1.0 / 1048576.0)
    q = a / step
    g = np.where(q >= 0, np.floor(q + 0.5), -np.floor(-q + 0.5))
    err = np.abs(g * step - a).max()
    assert err <= bound, (err, bound)
    return g.astype(np.int64), step, bound, err / bound


class Mesh:
    """The mesh order of stm__array_mesh_build: breadth first from each unvisited vertex
    in id order over the sorted edge graph; up to 4 earlier neighbours (smallest
    positions), up to 4 parallelograms from the hexahedra's quad faces in cell order, a
    solid (first hexahedron whose last corner in the order is the vertex)."""

    def __init__(self, hexes, V):
        adj = [set() for _ in range(V)]
        for h in hexes:
            for i, j in HEX_EDGES:
                adj[h[i]].add(int(h[j])); adj[h[j]].add(int(h[i]))
        self.adj = [sorted(s) for s in adj]
        pos = np.full(V, -1, np.int64)
        order = []
        for s in range(V):
            if pos[s] >= 0:
                continue
            pos[s] = len(order); order.append(s); head = len(order) - 1
            while head < len(order):
                v = order[head]; head += 1
                for w in self.adj[v]:
                    if pos[w] < 0:
                        pos[w] = len(order); order.append(w)
        self.order = np.array(order); self.pos = pos; self.V = V
        # earlier neighbours (positions)
        self.nb = []
        for p in range(V):
            qs = sorted(pos[w] for w in self.adj[order[p]] if pos[w] < p)
            self.nb.append(qs[:4])
        # parallelograms
        pg = [[] for _ in range(V)]
        for h in hexes:
            for f in HEX_FACES:
                v = [pos[h[k]] for k in f]
                for k in range(4):
                    p, a, b, c = v[k], v[(k + 1) % 4], v[(k + 2) % 4], v[(k + 3) % 4]
                    if a < p and b < p and c < p:
                        if a > c:
                            a, c = c, a
                        if (a, b, c) not in pg[p] and len(pg[p]) < 4:
                            pg[p].append((a, b, c))
        self.pg = pg
        # solids
        self.solid = [None] * V
        for h in hexes:
            ps = [pos[x] for x in h]
            last = int(np.argmax(ps))
            if ps.count(ps[last]) > 1 or self.solid[ps[last]] is not None:
                continue
            corners = {1: [], 2: [], 3: []}
            for k in range(8):
                if k == last:
                    continue
                d = bin(XYZ[k] ^ XYZ[last]).count("1")
                corners[d].append(ps[k])
            self.solid[ps[last]] = (corners[1], corners[2], corners[3])
        # padded arrays for vectorised prediction
        self.pg_a = np.zeros((V, 4), np.int64); self.pg_b = np.zeros((V, 4), np.int64)
        self.pg_c = np.zeros((V, 4), np.int64); self.pg_n = np.zeros(V, np.int64)
        self.nb_i = np.zeros((V, 4), np.int64); self.nb_n = np.zeros(V, np.int64)
        self.sol = np.zeros((V, 7), np.int64); self.sol_ok = np.zeros(V, bool)
        for p in range(V):
            for k, (a, b, c) in enumerate(pg[p]):
                self.pg_a[p, k], self.pg_b[p, k], self.pg_c[p, k] = a, b, c
            self.pg_n[p] = len(pg[p])
            for k, q in enumerate(self.nb[p]):
                self.nb_i[p, k] = q
            self.nb_n[p] = len(self.nb[p])
            if self.solid[p] is not None:
                c1, c2, c3 = self.solid[p]
                self.sol[p] = c1 + c2 + c3; self.sol_ok[p] = True


def llround(x):
    return np.where(x >= 0, np.floor(x + 0.5), -np.floor(-x + 0.5)).astype(np.int64)


def _mean_pg(m, X):
    """[F,V,C] in position order -> mean of the parallelograms' a+c-b (NaN where none)."""
    v = X[:, m.pg_a] + X[:, m.pg_c] - X[:, m.pg_b]       # F,V,4,C
    w = (np.arange(4)[None, :] < m.pg_n[:, None])[None, :, :, None]
    s = (v * w).sum(2).astype(float)
    n = np.maximum(m.pg_n, 1)[None, :, None]
    return s / n


def _mean_nb(m, X):
    v = X[:, m.nb_i]
    w = (np.arange(4)[None, :] < m.nb_n[:, None])[None, :, :, None]
    return (v * w).sum(2).astype(float) / np.maximum(m.nb_n, 1)[None, :, None]


def _solid(m, X):
    v = X[:, m.sol]                                       # F,V,7,C
    sg = np.array([1, 1, 1, -1, -1, -1, 1])[None, None, :, None]
    return (v * sg).sum(2)


def spatial(m, Xp, solid):
    """Spatial mesh prediction of Xp [F,V,C] (position order), integers."""
    F, V, C = Xp.shape
    pred = np.zeros_like(Xp)
    haspg = m.pg_n > 0; hasnb = (m.nb_n > 0) & ~haspg
    pred[:, haspg] = llround(_mean_pg(m, Xp))[:, haspg]
    pred[:, hasnb] = llround(_mean_nb(m, Xp))[:, hasnb]
    if solid:
        pred[:, m.sol_ok] = _solid(m, Xp)[:, m.sol_ok]
    return pred, haspg | hasnb | (m.sol_ok if solid else False)


def predict(G, m, p):
    """Prediction [F,V,C] of the grid G [F,V,C] (tuple order) with predictor p of
    array_codec.c (0..7), chunks of 16 frames; returned in position order for the mesh
    predictors, tuple order otherwise (with the values in the same order)."""
    F, V, C = G.shape
    hp = (np.arange(F) % CHUNK != 0)[:, None, None]       # has_prev
    if p < 4:
        X = G
        prev = np.concatenate([np.zeros_like(X[:1]), X[:-1]])
        tup = np.concatenate([np.zeros_like(X[:, :1]), X[:, :-1]], 1)
        tprev = np.concatenate([np.zeros_like(prev[:, :1]), prev[:, :-1]], 1)
        if p == 0:
            pred = np.zeros_like(X)
        elif p == 1:
            pred = tup
        elif p == 2:
            pred = np.where(hp, prev, tup)
        else:
            pred = np.where(hp, prev + tup - tprev, tup)
        return X, pred
    X = G[:, m.order]
    prev = np.concatenate([np.zeros_like(X[:1]), X[:-1]])
    solid = p >= 6
    sp, has = spatial(m, X, solid)
    sp = np.where(has[None, :, None], sp, np.where(hp, prev, 0))
    if p in (4, 6):
        return X, sp
    # Lorenzo: prev + spatial prediction of the change (exactly: mean of changes)
    D = X - prev
    dp, _ = spatial(m, D, solid)
    lor = prev + np.where(has[None, :, None], dp, 0)
    return X, np.where(hp, lor, sp)


# ---- the adaptive binary coder's code length ----

@nb.njit(cache=True)
def _bitcost(tab, i, bit, LOG):
    p = tab[i]
    if bit == 0:
        c = LOG[p]
        tab[i] = p + ((4096 - p) >> 5)
    else:
        c = LOG[4096 - p]
        tab[i] = p - (p >> 5)
    return c


@nb.njit(cache=True)
def code_length(res, stream, zctx, cctx, sctx, nz, nc, ns, LOG):
    """Bits of residuals res (int64) coded in order, the models reset where stream
    changes; zero flag in context zctx[i] (< nz), sign in sctx[i], the bit-length class as
    a 6-level tree in cctx[i], two mantissa bits per class (as array_codec.c), the rest
    raw.  Returns the total and the per-value bits."""
    n = res.shape[0]
    per = np.zeros(n)
    zt = np.full(nz, 2048, np.int64); st = np.full(ns, 2048, np.int64)
    ct = np.full((nc, 64), 2048, np.int64); mt = np.full((64, 3), 2048, np.int64)
    cur = -1
    total = 0.0
    for i in range(n):
        if stream[i] != cur:
            cur = stream[i]
            zt[:] = 2048; st[:] = 2048; ct[:, :] = 2048; mt[:, :] = 2048
        r = res[i]
        b = 0.0
        if r == 0:
            b += _bitcost(zt, zctx[i], 0, LOG)
        else:
            b += _bitcost(zt, zctx[i], 1, LOG)
            neg = 1 if r < 0 else 0
            mag = -r if r < 0 else r
            b += _bitcost(st, sctx[i], neg, LOG)
            cls = 0
            t = mag
            while t > 1:
                t >>= 1
                cls += 1
            node = 1
            row = ct[cctx[i]]
            for k in range(5, -1, -1):
                bit = (cls >> k) & 1
                b += _bitcost(row, node, bit, LOG)
                node = 2 * node + bit
            if cls >= 1:
                b1 = (mag >> (cls - 1)) & 1
                b += _bitcost(mt[cls], 0, b1, LOG)
                if cls >= 2:
                    b += _bitcost(mt[cls], 1 + b1, (mag >> (cls - 2)) & 1, LOG)
                    b += cls - 2
        per[i] = b
        total += b
    return total, per


LOG = -np.log2(np.maximum(np.arange(4097), 1) / 4096.0)


def prev_ctx(res, stream):
    """array_codec.c's context: 0 after a zero (or at a stream's start), 1 after a
    residual of class < 3, 2 otherwise."""
    mag = np.abs(res)
    c = np.where(mag == 0, 0, np.where(mag < 8, 1, 2))
    ctx = np.concatenate([[0], c[:-1]])
    start = np.concatenate([[True], stream[1:] != stream[:-1]])
    ctx[start] = 0
    return ctx.astype(np.int64)


def streams_order(R):
    """R [F,V,C] (in coding order of vertices) -> flat residuals in coding order
    (per chunk, per component, frames, vertices) and the stream ids."""
    F, V, C = R.shape
    chunk = np.arange(F) // CHUNK
    Rt = np.transpose(R, (0, 2, 1))                        # F,C,V
    stream = (chunk[:, None, None] * C + np.arange(C)[None, :, None]) * np.ones((1, 1, V), np.int64)
    # order: by stream, then frame, then vertex
    key = np.lexsort((np.broadcast_to(np.arange(V), Rt.shape).ravel(),
                      np.broadcast_to(np.arange(F)[:, None, None], Rt.shape).ravel(),
                      stream.ravel()))
    return key, Rt.ravel()[key], stream.ravel()[key]


def baseline_bits(res, stream):
    ctx = prev_ctx(res, stream)
    z = np.zeros_like(ctx)
    tot, per = code_length(res, stream, ctx, ctx, z, 3, 3, 1, LOG)
    return tot, per
