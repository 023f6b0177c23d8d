"""Noise-shaping candidates on top of the core model (core.py).

Every method maps (ctx, D, params) -> (decoded trajectories Xr [V,3F], bits, info).
ctx holds the data set's Fit, Mesh, Metrics.  Rates count the quantized basis and mean
(side) + the coefficients' integers after the mesh prediction (zeroth-order entropy)
+ whatever the method sends besides (filter weights, anchors).
"""
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from core import round_half_away, coeff_bits, entropy_bits


class Ctx:
    def __init__(self, fit, mesh, met):
        self.fit, self.mesh, self.met = fit, mesh, met
        self.cache = {}

    def model(self, D, keep=4.0):
        bf = getattr(self, 'basis_factor', 1.0)
        key = ('model', D, keep, bf)
        if key not in self.cache:
            self.cache[key] = self.fit.quantized_model(D, keep=keep, basis_factor=bf)
        return self.cache[key]


def with_basis_factor(fn, bf):
    """run method fn with the basis and mean quantized with step bf*D/S_j (bf*D/sqrt(V))"""
    def g(ctx, D, **kw):
        old = getattr(ctx, 'basis_factor', 1.0)
        ctx.basis_factor = bf
        try:
            return fn(ctx, D, **kw)
        finally:
            ctx.basis_factor = old
    return g


# ------------------------------------------------------------------ baseline
def baseline(ctx, D, keep=4.0):
    m, Wq, C, side = ctx.model(D, keep)
    Q = round_half_away(C / D).astype(np.int64)
    cb, _ = coeff_bits(Q, ctx.mesh)
    return ctx.fit.recon(m, Wq, Q * D), cb + side, dict(k=Q.shape[1])


def truncation(ctx, k):
    f = ctx.fit
    W = f.W[:, :k]
    C = f.Xc @ W
    return f.m + C @ W.T, float('nan'), dict(k=k)


# ------------------------------------------------------------------ 4: per-component step
def percomp_step(ctx, D, alpha=0.5, keep=4.0):
    """step of component j: D_j = D * (S_0/S_j)^alpha (alpha<0: finer steps at high j)"""
    m, Wq, C, side = ctx.model(D, keep)
    k = C.shape[1]
    S = ctx.fit.S[:k]
    Dj = D * (S[0] / S) ** alpha
    Q = round_half_away(C / Dj).astype(np.int64)
    cb, _ = coeff_bits(Q, ctx.mesh)
    return ctx.fit.recon(m, Wq, Q * Dj), cb + side + 16 * 2, dict(k=k)


# ------------------------------------------------------------------ 2: decoder filter
def _smooth_ops(ctx, kind):
    key = ('S', kind)
    if key not in ctx.cache:
        mesh = ctx.mesh
        if kind == 'uniform':
            S = mesh.S
        else:  # cotangent weights of the average shape
            f = ctx.fit
            Xavg = f.X.reshape(f.V, 3, f.F).mean(2)
            if isinstance(kind, tuple):  # ('cotq', Dq): the average shape as the decoder has it
                Xavg = round_half_away(Xavg / kind[1]) * kind[1]
            W = mesh.cot_laplacian(Xavg)
            W.data = np.maximum(W.data, 0)  # clamp obtuse weights: keep a convex average
            d = np.asarray(W.sum(1)).ravel()
            S = sp.diags(np.where(d > 0, 1 / np.maximum(d, 1e-300), 0)) @ W
        ctx.cache[key] = S.tocsr()
    return ctx.cache[key]


def decoder_filter(ctx, D, taps=2, per_comp=True, kind='uniform', keep=4.0, wbits=16):
    """decoded coefficients Cq; Chat_j = sum_t w_tj S^t Cq_j, t = 0..taps, weights fitted by
    least squares against the encoder's C (per component, or one set for all)."""
    m, Wq, C, side = ctx.model(D, keep)
    Q = round_half_away(C / D).astype(np.int64)
    cb, _ = coeff_bits(Q, ctx.mesh)
    Cq = Q * D
    if kind == 'cotdec':   # cotangent weights of the decoded (unfiltered) average shape
        f = ctx.fit
        mbar = m.reshape(3, f.F).mean(1)
        wbar = Wq.reshape(3, f.F, -1).mean(1)
        S = cot_smooth(ctx.mesh, mbar[None, :] + Cq @ wbar.T, cap=3.0)
    else:
        S = _smooth_ops(ctx, kind)
    B = [Cq]
    for t in range(taps):
        B.append(S @ B[-1])
    k = C.shape[1]
    Ch = np.zeros_like(Cq)
    nw = 0
    if per_comp:
        for j in range(k):
            M = np.stack([b[:, j] for b in B], 1)
            w = np.linalg.lstsq(M, C[:, j], rcond=None)[0]
            Ch[:, j] = M @ w
        nw = (taps + 1) * k
    else:
        M = np.stack([b.ravel() for b in B], 1)
        w = np.linalg.lstsq(M, C.ravel(), rcond=None)[0]
        Ch = (M @ w).reshape(Cq.shape)
        nw = taps + 1
    return ctx.fit.recon(m, Wq, Ch), cb + side + wbits * nw, dict(k=k)


# ------------------------------------------------------------------ 1: high-pass quantization
def _anchors_fps(mesh, frac):
    """farthest-point anchors in hop distance (multi-source BFS distances)"""
    from scipy.sparse.csgraph import shortest_path
    V = mesh.V
    n = max(1, int(round(frac * V)))
    d = np.full(V, np.inf)
    a = [int(mesh.order[0])]
    for i in range(n - 1):
        di = shortest_path(mesh.Adj, unweighted=True, indices=a[-1], directed=False)
        d = np.minimum(d, di)
        dd = np.where(np.isinf(d), 1e9, d)
        a.append(int(np.argmax(dd)))
    return np.array(a, np.int64)


def _piece_roots(mesh):
    """lowest-numbered vertex of every connected piece (the codec's BFS roots): without an
    anchor a piece's Laplacian system is singular"""
    from scipy.sparse.csgraph import connected_components
    nc, lab = connected_components(mesh.Adj, directed=False)
    roots = np.full(nc, mesh.V, np.int64)
    np.minimum.at(roots, lab, np.arange(mesh.V))
    return roots


def _anchors(mesh, frac, fps=False):
    return np.union1d(_anchors0(mesh, frac, fps), _piece_roots(mesh))


def _anchors0(mesh, frac, fps=False):
    if fps:
        if not hasattr(mesh, '_fps'):
            mesh._fps = {}
        if frac not in mesh._fps:
            mesh._fps[frac] = _anchors_fps(mesh, frac)
        return mesh._fps[frac]
    return _anchors_reg(mesh, frac)


def _anchors_reg(mesh, frac):
    """farthest-first in hop distance would be best; a regular subsample of the BFS order
    spreads anchors over the surface well enough"""
    V = mesh.V
    n = max(1, int(round(frac * V)))
    return mesh.order[np.linspace(0, V - 1, n).astype(np.int64)]


def avg_shape_bits(ctx, Dq):
    f = ctx.fit
    Xavg = f.X.reshape(f.V, 3, f.F).mean(2)
    Q = round_half_away(Xavg / Dq).astype(np.int64)
    return coeff_bits(Q, ctx.mesh)[0]


def highpass(ctx, D, beta=1.0, anchor_frac=0.01, anchor_w=1.0, kind='uniform', keep=4.0,
             dd_scale=1.0, cotq=None, fps=False, skip0=False, anchor_step=1.0):
    if cotq is not None:   # the Laplacian of the average shape quantized with step cotq*D
        kind = ('cotq', cotq * D)
    """quantize delta = (I - beta S) C with step Dd = dd_scale*D; anchors' coefficients with
    step D; decoder: least squares [L; w I_a] x = [delta'; w a'] (Sorkine et al. 2003)."""
    m, Wq, C, side = ctx.model(D, keep)
    mesh = ctx.mesh
    V = mesh.V
    S = _smooth_ops(ctx, kind)
    L = (sp.identity(V) - beta * S).tocsr()
    Dd = dd_scale * D
    delta = L @ C
    Qd = round_half_away(delta / Dd).astype(np.int64)
    bits = 0.0
    for j in range(C.shape[1]):
        bits += entropy_bits(Qd[:, j]) + 8
    key = ('hp', beta, anchor_frac, anchor_w, kind, D if isinstance(kind, tuple) else 0, fps)
    anc = _anchors(mesh, anchor_frac, fps) if anchor_frac > 0 else np.zeros(0, np.int64)
    if key not in ctx.cache:
        if len(anc):
            Aa = sp.csr_matrix((np.full(len(anc), anchor_w), (np.arange(len(anc)), anc)), shape=(len(anc), V))
            M = sp.vstack([L, Aa]).tocsr()
        else:
            Aa = None; M = L
        ctx.cache[key] = (M, Aa, spla.splu((M.T @ M).tocsc()))
    M, Aa, lu = ctx.cache[key]
    rhs = [Qd * Dd]
    if len(anc):
        Da = anchor_step * D
        Qa = round_half_away(C[anc] / Da).astype(np.int64)
        # anchors: their integers predicted from the previous anchor in order (cheap model)
        for j in range(C.shape[1]):
            bits += entropy_bits(np.diff(Qa[:, j], prepend=0)) + 8
        rhs.append(anchor_w * Qa * Da)
    R = np.vstack(rhs)
    Ch = lu.solve(M.T @ R)
    if skip0:   # component 0 (the shape) coded as in the baseline
        Q0 = round_half_away(C[:, :1] / D).astype(np.int64)
        bits += coeff_bits(Q0, mesh)[0] - (entropy_bits(Qd[:, 0]) + 8)
        if len(anc):
            bits -= entropy_bits(np.diff(Qa[:, 0], prepend=0)) + 8
        Ch[:, 0] = Q0[:, 0] * D
    if isinstance(kind, tuple):
        bits += avg_shape_bits(ctx, kind[1])
    return ctx.fit.recon(m, Wq, Ch), bits + side, dict(k=C.shape[1])


# ------------------------------------------------------------------ 5: noise feedback
def _causal_weights(ctx, kind):
    """row-normalised weights over the already visited neighbours (BFS order): uniform,
    cotangent of the average shape (clamped >= 0, uniform where all clamp to 0), or the
    parallelogram predictor ('par')"""
    key = ('causal', kind)
    if key in ctx.cache:
        return ctx.cache[key]
    mesh = ctx.mesh
    if kind == 'uniform':
        P = mesh.P_avg
    elif kind == 'par':
        P = mesh.P_par
    else:
        f = ctx.fit
        Xavg = f.X.reshape(f.V, 3, f.F).mean(2)
        W = mesh.cot_laplacian(Xavg).tocoo()
        w = np.maximum(W.data, 0) + 1e-3 * np.abs(W.data).mean()
        msk = mesh.pos[W.col] < mesh.pos[W.row]
        r, c, w = W.row[msk], W.col[msk], w[msk]
        tot = np.bincount(r, w, mesh.V)
        P = sp.csr_matrix((w / tot[r], (r, c)), shape=(mesh.V, mesh.V))
    P = P.tocsr(); P.sort_indices()
    ctx.cache[key] = P
    return P


def noise_feedback(ctx, D, beta=0.7, keep=4.0, kind='uniform', anchor_frac=0.0):
    """sequential in the BFS order: target of v = C_v + beta * mean error of its visited
    neighbours (positive feedback: the error becomes low-pass along the surface).  The
    decoder is the baseline decoder."""
    m, Wq, C, side = ctx.model(D, keep)
    mesh = ctx.mesh
    P = _causal_weights(ctx, kind)
    indptr, ind, val = P.indptr, P.indices, P.data
    isanc = np.zeros(mesh.V, bool)
    if anchor_frac > 0:
        isanc[_anchors(mesh, anchor_frac)] = True
    E = np.zeros_like(C)
    Q = np.zeros(C.shape, np.int64)
    for v in mesh.order:
        a, b = indptr[v], indptr[v + 1]
        t = C[v]
        if b > a and not isanc[v]:
            t = t + beta * (val[a:b] @ E[ind[a:b]])
        q = round_half_away(t / D)
        Q[v] = q
        E[v] = q * D - C[v]
    cb, _ = coeff_bits(Q, mesh)
    return ctx.fit.recon(m, Wq, Q * D), cb + side, dict(k=C.shape[1])


# ------------------------------------------------------------------ 3: RDO rounding
def _colouring2(mesh):
    """greedy distance-2 colouring (classes of vertices whose updates do not interact
    through L^T L)"""
    A = mesh.Adj
    A2 = (A @ A + A).tocsr()
    indptr, ind = A2.indptr, A2.indices
    col = np.full(mesh.V, -1, np.int64)
    for v in range(mesh.V):
        used = set(col[ind[indptr[v]:indptr[v + 1]]].tolist())
        c = 0
        while c in used:
            c += 1
        col[v] = c
    return [np.flatnonzero(col == c) for c in range(col.max() + 1)]


def rdo_round(ctx, D, mu=0.1, sweeps=4, lam=0.0, kind='uniform', keep=4.0, order=1):
    """choose each integer among round(C/D)-1 .. +1 to minimise
    ||L^order e||^2 + mu ||e||^2 (+ lam * D^2 * |q - round(Pq)| as a rate proxy, not used
    by default), e = qD - C; iterated conditional modes over a distance-2 colouring."""
    m, Wq, C, side = ctx.model(D, keep)
    mesh = ctx.mesh
    V = mesh.V
    S = _smooth_ops(ctx, kind)
    L = (sp.identity(V) - S).tocsr()
    Lo = L if order == 1 else (L @ L).tocsr()
    M = (Lo.T @ Lo + mu * sp.identity(V)).tocsr()
    diag = M.diagonal()
    key = ('col2',)
    if key not in ctx.cache:
        ctx.cache[key] = _colouring2(mesh) if order == 1 else None
    classes = ctx.cache[key]
    if classes is None:
        classes = [np.random.default_rng(0).permutation(V)[i::40] for i in range(40)]
    Q0 = round_half_away(C / D)
    Q = Q0.copy()
    E = Q * D - C
    ME = M @ E
    for s in range(sweeps):
        changed = 0
        for cls in classes:
            best = np.zeros((len(cls), C.shape[1]))
            bestd = np.zeros_like(best)
            for dq in (-1.0, 1.0):
                nq = Q[cls] + dq
                ok = np.abs(nq - Q0[cls]) <= 1
                d = dq * D
                dE = 2 * d * ME[cls] + d * d * diag[cls][:, None]
                upd = ok & (dE < best)
                best = np.where(upd, dE, best)
                bestd = np.where(upd, dq, bestd)
            if not np.any(bestd):
                continue
            changed += int((bestd != 0).sum())
            Q[cls] += bestd
            dEv = np.zeros_like(E); dEv[cls] = bestd * D
            E[cls] += bestd * D
            ME += M @ dEv
        if changed == 0:
            break
    Qi = Q.astype(np.int64)
    cb, _ = coeff_bits(Qi, mesh)
    return ctx.fit.recon(m, Wq, Qi * D), cb + side, dict(k=C.shape[1])


# ------------------------------------------------------------------ pyramid (lifting) coding
def build_pyramid(mesh, max_deg=12, min_frac=0.005, seed=0, weights='uniform', Xavg=None):
    """graph decimation by maximal independent sets: levels[l] = (fine ids, prediction
    matrix rows from the coarser vertices), finest first; 'coarsest' = ids left"""
    V = mesh.V
    A = mesh.Adj.tocsr().astype(bool).astype(np.float64)
    alive = np.ones(V, bool)
    levels = []
    rng = np.random.default_rng(seed)
    while alive.sum() > max(16, min_frac * V):
        ids = np.flatnonzero(alive)
        deg = np.asarray(A[ids][:, ids].sum(1)).ravel() if False else np.asarray(A.sum(1)).ravel()[ids]
        # greedy MIS: low degree first, random tie break
        order = ids[np.lexsort((rng.random(len(ids)), deg))]
        taken = np.zeros(V, bool); blocked = np.zeros(V, bool)
        indptr, ind = A.indptr, A.indices
        for v in order:
            if blocked[v] or deg_of(A, v) > max_deg or deg_of(A, v) == 0:
                continue
            taken[v] = True; blocked[v] = True
            blocked[ind[indptr[v]:indptr[v + 1]]] = True
        fine = np.flatnonzero(taken)
        if len(fine) < 0.02 * alive.sum():
            break
        # prediction of fine vertices from their (coarse) neighbours
        Af = A[fine].tocoo()
        if weights == 'uniform':
            w = np.ones(len(Af.data))
        else:  # inverse distance on the average shape
            d = np.linalg.norm(Xavg[fine[Af.row]] - Xavg[Af.col], axis=1)
            w = 1.0 / np.maximum(d, 1e-12)
        tot = np.bincount(Af.row, w, len(fine))
        P = sp.csr_matrix((w / tot[Af.row], (Af.row, Af.col)), shape=(len(fine), V))
        levels.append((fine, P))
        # coarse graph: drop fine vertices, join coarse vertices that shared a fine one
        alive[fine] = False
        Ff = sp.diags(taken.astype(float))
        A2 = A @ Ff @ A
        A = ((A + A2) > 0).astype(np.float64)
        keep = sp.diags(alive.astype(float))
        A = (keep @ A @ keep).tocsr()
        A.setdiag(0); A.eliminate_zeros()
    return levels, np.flatnonzero(alive)


def deg_of(A, v):
    return A.indptr[v + 1] - A.indptr[v]


def pyramid(ctx, D, g=1.41, closed=False, weights='uniform', keep=4.0, max_deg=12):
    """open-loop (lifting synthesis) pyramid: coarsest vertices quantized with D g^L, level
    l (0 = finest) residuals against the prediction from the ORIGINAL coarser values
    quantized with D g^l; decoder: x_fine' = P x_coarse' + q D_l (errors interpolate up:
    shaped to low frequencies, bounded by the level steps).  closed=True predicts from the
    decoded values instead (white error)."""
    m, Wq, C, side = ctx.model(D, keep)
    key = ('pyr', weights, max_deg)
    if key not in ctx.cache:
        f = ctx.fit
        Xavg = f.X.reshape(f.V, 3, f.F).mean(2)
        ctx.cache[key] = build_pyramid(ctx.mesh, max_deg=max_deg, weights=weights, Xavg=Xavg)
    levels, coarsest = ctx.cache[key]
    L = len(levels)
    Ch = np.zeros_like(C)
    bits = 0.0
    Dc = D * g ** L
    Qc = round_half_away(C[coarsest] / Dc)
    Ch[coarsest] = Qc * Dc
    for j in range(C.shape[1]):
        bits += entropy_bits(Qc[:, j]) + 8
    for l in range(L - 1, -1, -1):
        fine, P = levels[l]
        Dl = D * g ** l
        pred_dec = P @ Ch
        pred = pred_dec if closed else P @ C
        q = round_half_away((C[fine] - pred) / Dl)
        Ch[fine] = pred_dec + q * Dl
        for j in range(C.shape[1]):
            bits += entropy_bits(q[:, j]) + 8
    return ctx.fit.recon(m, Wq, Ch), bits + side, dict(k=C.shape[1], levels=L)


# ------------------------------------------------------------------ high-pass, decodable geometry
def cot_smooth(mesh, X, cap=None, eps=1e-3):
    """row-normalised cotangent weights of shape X, clamped to [0, cap] (cap None: 1e3)"""
    W = mesh.cot_laplacian(X).tocoo()
    w = np.clip(W.data, 0, cap if cap else 1e3)
    w = w + eps * max(np.abs(w).mean(), 1e-30)
    W = sp.csr_matrix((w, (W.row, W.col)), shape=W.shape)
    d = np.asarray(W.sum(1)).ravel()
    return (sp.diags(np.where(d > 0, 1 / np.maximum(d, 1e-300), 0)) @ W).tocsr()


def hp2(ctx, D, anchor_frac=0.02, j0=1, geom='dec', cap=None, keep=4.0, anchor_step=1.0,
        fps=True, uniform_mix=0.0):
    """components < j0 coded as in the baseline; the decoder builds the cotangent Laplacian of
    the average shape it can already decode (mean + components < j0, geom='dec'), or of the
    original average shape (geom='orig', not decodable: the bound); components >= j0 by
    high-pass quantization with anchors (farthest-point, step anchor_step*D)."""
    m, Wq, C, side = ctx.model(D, keep)
    mesh, f = ctx.mesh, ctx.fit
    V, F = f.V, f.F
    k = C.shape[1]
    j0 = min(j0, k)
    Q0 = round_half_away(C[:, :j0] / D)
    bits = coeff_bits(Q0.astype(np.int64), mesh)[0] if j0 > 0 else 0.0
    if geom == 'orig':
        Xg = f.X.reshape(V, 3, F).mean(2)
    else:
        mbar = m.reshape(3, F).mean(1)
        wbar = Wq[:, :j0].reshape(3, F, j0).mean(1)       # 3 x j0
        Xg = mbar[None, :] + (Q0 * D) @ wbar.T
    S = cot_smooth(mesh, Xg, cap)
    if uniform_mix > 0:
        S = ((1 - uniform_mix) * S + uniform_mix * mesh.S).tocsr()
    L = (sp.identity(V) - S).tocsr()
    anc = _anchors(mesh, anchor_frac, fps)
    Da = anchor_step * D
    Aa = sp.csr_matrix((np.ones(len(anc)), (np.arange(len(anc)), anc)), shape=(len(anc), V))
    M = sp.vstack([L, Aa]).tocsr()
    Ch = np.zeros_like(C)
    Ch[:, :j0] = Q0 * D
    if k > j0:
        Cr = C[:, j0:]
        Qd = round_half_away((L @ Cr) / D)
        Qa = round_half_away(Cr[anc] / Da)
        for j in range(Cr.shape[1]):
            bits += entropy_bits(Qd[:, j]) + 8 + entropy_bits(np.diff(Qa[:, j], prepend=0)) + 8
        lu = spla.splu((M.T @ M).tocsc())
        Ch[:, j0:] = lu.solve(M.T @ np.vstack([Qd * D, Qa * Da]))
    return f.recon(m, Wq, Ch), bits + side, dict(k=k)
