"""Numpy model of the trajectory codec's core (one group), metrics and rate estimate.

Written for the noise-shaping study of libstm issue 17.  See RESULTS.md.
"""
import os, struct, time
import numpy as np
import scipy.sparse as sp

DATA = os.environ.get('STM_SHARED_DATA', os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                  '..', '..', '..', '..', 'shared', 'data'))


# ---------------------------------------------------------------- loading
def load(name, max_frames=None, frame_step=1):
    with open(f'{DATA}/{name}/{name}.pc2', 'rb') as f:
        hdr = f.read(32)
        sig, ver, npts, start, rate, nsamp = struct.unpack('<12siiffi', hdr)
        a = np.frombuffer(f.read(), dtype='<f4', count=nsamp * npts * 3)
    A = a.reshape(nsamp, npts, 3)
    A = A[::frame_step]
    if max_frames:
        A = A[:max_frames]
    tris = []
    with open(f'{DATA}/{name}/{name}.obj') as f:
        for line in f:
            if line.startswith('f '):
                ids = [int(t.split('/')[0]) - 1 for t in line.split()[1:]]
                for i in range(1, len(ids) - 1):
                    tris.append((ids[0], ids[i], ids[i + 1]))
    T = np.array(tris, dtype=np.uint32)
    return np.ascontiguousarray(A, dtype=np.float32), T


# ---------------------------------------------------------------- mesh
class Mesh:
    def __init__(self, T, V):
        self.T = T.astype(np.int64)
        self.V = V
        t = self.T
        e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
        e = np.sort(e, axis=1)
        e = np.unique(e, axis=0)
        self.E = e
        n = V
        Adj = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                            shape=(n, n)).tocsr()
        Adj.data[:] = 1.0
        self.Adj = Adj
        self.deg = np.asarray(Adj.sum(1)).ravel()
        dinv = np.where(self.deg > 0, 1.0 / np.maximum(self.deg, 1), 0.0)
        # uniform Laplacian (I - D^-1 A); "smooth" operator S = D^-1 A
        self.S = sp.diags(dinv) @ Adj
        self.Lu = sp.identity(n) - self.S
        self._bfs()

    def _bfs(self):
        V = self.V
        indptr, ind = self.Adj.indptr, self.Adj.indices
        order = np.full(V, -1, np.int64)
        pos = np.full(V, -1, np.int64)
        k = 0
        for s in range(V):
            if pos[s] >= 0:
                continue
            pos[s] = k; order[k] = s; k += 1
            head = k - 1
            while head < k:
                v = order[head]; head += 1
                for u in np.sort(ind[indptr[v]:indptr[v + 1]]):
                    if pos[u] < 0:
                        pos[u] = k; order[k] = u; k += 1
        self.order, self.pos = order, pos
        # neighbour-average predictor over already visited neighbours
        rows, cols, vals = [], [], []
        A = self.Adj.tocoo()
        m = pos[A.col] < pos[A.row]
        r, c = A.row[m], A.col[m]
        cnt = np.bincount(r, minlength=V)
        self.P_avg = sp.csr_matrix((1.0 / cnt[r], (r, c)), shape=(V, V))
        # parallelogram predictor: triangle (v,a,b) with a,b visited before v, edge ab
        # borders a triangle (a,b,d) with d visited before v
        t = self.T
        edge_tris = {}
        for ti, (x, y, z) in enumerate(t):
            for (p, q, o) in ((x, y, z), (y, z, x), (z, x, y)):
                edge_tris.setdefault((min(p, q), max(p, q)), []).append(o)
        pr, pc, pv = [], [], []
        for (x, y, z) in t:
            for (v, a, b) in ((x, y, z), (y, z, x), (z, x, y)):
                if pos[a] < pos[v] and pos[b] < pos[v]:
                    for d in edge_tris[(min(a, b), max(a, b))]:
                        if d != v and pos[d] < pos[v]:
                            pr += [v, v, v]; pc += [a, b, d]; pv += [1.0, 1.0, -1.0]
        pr = np.array(pr, np.int64); pc = np.array(pc, np.int64); pv = np.array(pv)
        npar = np.bincount(pr, minlength=V) / 3.0
        P = sp.csr_matrix((pv / npar[pr], (pr, pc)), shape=(V, V))
        has_par = npar > 0
        # vertices without a parallelogram fall back on the neighbour average
        fb = sp.diags((~has_par).astype(float)) @ self.P_avg
        self.P_par = (P + fb).tocsr()
        self.has_par = has_par

    def cot_laplacian(self, X):
        """cotangent Laplacian weights of the mesh with positions X [V,3]: (W, area)"""
        t = self.T
        p = X[t]
        W = sp.csr_matrix((self.V, self.V))
        rows, cols, vals = [], [], []
        for i in range(3):
            a, b, c = i, (i + 1) % 3, (i + 2) % 3
            u = p[:, b] - p[:, a]; w = p[:, c] - p[:, a]
            cr = np.linalg.norm(np.cross(u, w), axis=1)
            cot = (u * w).sum(1) / np.maximum(cr, 1e-30)
            cot = np.clip(cot, -1e3, 1e3)
            rows.append(t[:, b]); cols.append(t[:, c]); vals.append(0.5 * cot)
        r = np.concatenate(rows); c = np.concatenate(cols); v = np.concatenate(vals)
        W = sp.coo_matrix((np.r_[v, v], (np.r_[r, c], np.r_[c, r])), shape=(self.V, self.V)).tocsr()
        return W


def round_half_away(x):
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


# ---------------------------------------------------------------- rate
def entropy_bits(q):
    """empirical zeroth-order entropy (total bits) of an integer array"""
    q = np.asarray(q).ravel().astype(np.int64)
    if q.size == 0:
        return 0.0
    _, c = np.unique(q, return_counts=True)
    p = c / q.size
    return float(-(c * np.log2(p)).sum())


def class_bits(q):
    """cost with an Elias-like class model (for short series: basis, mean):
    entropy of the bit-length class + sign + raw mantissa bits"""
    q = np.asarray(q).ravel().astype(np.int64)
    if q.size == 0:
        return 0.0
    a = np.abs(q)
    cls = np.where(a > 0, np.floor(np.log2(np.maximum(a, 1))).astype(np.int64) + 1, 0)
    return entropy_bits(cls) + float((a > 0).sum()) + float(np.maximum(cls - 1, 0).sum()) + 8.0 * 1


def coeff_bits(Q, mesh, per_column=True):
    """rate of the integer coefficients Q [V,k] after the mesh prediction: per column the
    best of parallelogram / neighbour average / none (zeroth-order entropy each)."""
    if Q.shape[1] == 0:
        return 0.0, []
    Qf = Q.astype(np.float64)
    preds = [round_half_away(mesh.P_par @ Qf), round_half_away(mesh.P_avg @ Qf), np.zeros_like(Qf)]
    total = 0.0; choice = []
    for j in range(Q.shape[1]):
        b = [entropy_bits(Q[:, j] - p[:, j]) for p in preds]
        i = int(np.argmin(b)); choice.append(i)
        total += b[i] + 8  # + one byte per column for the choice / model
    return total, choice


def temporal_series_bits(Qb, tau):
    """basis / mean columns: each of 3 axis series of tau integers, best of 0/1/2nd order
    prediction along time per column, class model."""
    total = 0.0
    Qb = np.atleast_2d(Qb)
    for j in range(Qb.shape[1]):
        s = Qb[:, j].reshape(3, tau).astype(np.int64)
        r0 = s
        r1 = np.diff(s, axis=1, prepend=0)
        r2 = s.copy(); r2[:, 2:] = s[:, 2:] - 2 * s[:, 1:-1] + s[:, :-2]; r2[:, 1] = s[:, 1] - s[:, 0]
        total += min(class_bits(r) for r in (r0, r1, r2))
    return total


# ---------------------------------------------------------------- codec model
class Fit:
    """trajectory PCA of one group: X [V, 3 tau], layout axis-major (x(t), y(t), z(t))"""
    def __init__(self, A):
        F, V, _ = A.shape
        self.F, self.V = F, V
        X = np.transpose(A.astype(np.float64), (1, 2, 0)).reshape(V, 3 * F)
        self.X = X
        self.m = X.mean(0)
        Xc = X - self.m
        G = Xc.T @ Xc
        ev, W = np.linalg.eigh(G)
        idx = np.argsort(ev)[::-1]
        ev = np.maximum(ev[idx], 0); W = W[:, idx]
        self.S = np.sqrt(ev)
        self.W = W
        self.Xc = Xc

    def to_frames(self, Xr):
        V, F = self.V, self.F
        return np.ascontiguousarray(np.transpose(Xr.reshape(V, 3, F), (2, 0, 1)), dtype=np.float32)

    def k_for_step(self, D, keep=4.0):
        var = self.S ** 2 / self.V
        return int((var > keep * D * D / 12.0).sum())

    def quantized_model(self, D, k=None, keep=4.0, quant_basis=True, basis_factor=1.0):
        """returns (mean', basis' [3F,k], C [V,k] float coefficients refit to the
        decoded basis and mean, side bits)"""
        if k is None:
            k = self.k_for_step(D, keep)
        W = self.W[:, :k]; S = self.S[:k]
        side = 0.0
        if quant_basis:
            Db = D * basis_factor
            qm = round_half_away(self.m / (Db / np.sqrt(self.V)))
            m = qm * (Db / np.sqrt(self.V))
            Qw = round_half_away(W * S / Db)
            Wq = Qw * (Db / np.maximum(S, 1e-300))
            side += temporal_series_bits(qm[:, None], self.F) + temporal_series_bits(Qw, self.F)
        else:
            m = self.m; Wq = W
            side += 32.0 * (W.size + m.size)
        Xc = self.X - m
        if k > 0:
            C = np.linalg.lstsq(Wq, Xc.T, rcond=None)[0].T   # V x k
        else:
            C = np.zeros((self.V, 0))
        return m, Wq, C, side

    def recon(self, m, Wq, Cq):
        return m + Cq @ Wq.T


# ---------------------------------------------------------------- metrics
_sted_cache = {}


def normals(P, T):
    """P [F,V,3] -> unit vertex normals [F,V,3] (area-weighted face normals)"""
    T = T.astype(np.int64)
    p0, p1, p2 = P[:, T[:, 0]], P[:, T[:, 1]], P[:, T[:, 2]]
    fn = np.cross(p1 - p0, p2 - p0)
    # vectorised accumulation
    F, V = P.shape[0], P.shape[1]
    N = np.zeros((F, V, 3))
    for i in range(3):
        idx = T[:, i]
        M = sp.csr_matrix((np.ones(len(idx)), (idx, np.arange(len(idx)))), shape=(V, len(idx)))
        for ax in range(3):
            N[:, :, ax] += (M @ fn[:, :, ax].T).T
    n = np.linalg.norm(N, axis=2, keepdims=True)
    return N / np.where(n > 0, n, 1.0)


class Metrics:
    def __init__(self, A, T):
        import pystm.metrics as pm
        self.pm = pm
        self.A = A
        self.T = T.astype(np.uint32)
        self.N0 = normals(A.astype(np.float64), T)
        c = A.mean(1, keepdims=True)
        self.kg_den = float(np.sqrt(((A.astype(np.float64) - c) ** 2).sum()))

    def __call__(self, B):
        B = np.ascontiguousarray(B, dtype=np.float32)
        kg = 100.0 * float(np.sqrt(((self.A.astype(np.float64) - B) ** 2).sum())) / self.kg_den
        sted = float(self.pm.sted(self.A, B, self.T))
        N1 = normals(B.astype(np.float64), self.T)
        d = np.clip((self.N0 * N1).sum(2), -1, 1)
        ang = np.degrees(np.arccos(d)).ravel()
        return dict(kg=kg, sted=sted, nmean=float(ang.mean()), np95=float(np.percentile(ang, 95)),
                    nmax=float(ang.max()))


def fmt_row(r, keys=('bpvf', 'kg', 'sted', 'nmean', 'np95')):
    return ' | '.join(f'{r[k]:.4g}' if isinstance(r[k], float) else str(r[k]) for k in keys)
