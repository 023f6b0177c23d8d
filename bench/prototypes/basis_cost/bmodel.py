"""bmodel.py: the noise-shaping study's codec model (../noise_shaping/core.py), extended
with a bit split (coefficients / bases / means / labels) and the basis-cost variants of
this study.  Every variant returns the decoded trajectories and a dict of bits.

Variants (see RESULTS.md):
  base          per-group PCA, tied step D, basis and mean coded along time (the codec)
  union(ku, mu) one temporal basis U for the segment (the one-group PCA, rank r: the
                components whose one-group variance exceeds ku D^2/12), quantized once;
                every group's basis is U R_g, R_g (r x k_g) coded with step D/S_gj;
                mu: the group means as global mean + U a_g (else coded in full)
  resid(ku)     the exact group basis coded as U R_g + E_g (E_g the quantized residual
                outside span U, coded along time like a basis column)
  dct(c, f0)    basis and mean columns coded in an orthonormal DCT along time (same step),
                frequencies >= f0 * tau with step c times coarser
"""
import os, sys
import numpy as np
import scipy.fft as sfft
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'noise_shaping'))
from core import (load, Mesh, Fit, Metrics, round_half_away, entropy_bits, class_bits,
                  coeff_bits, temporal_series_bits)  # noqa: E402


def kmeans_groups(A, G, iters=10):
    """as ../noise_shaping/groups.py (the codec's traj_groups)"""
    F, V, _ = A.shape
    idx = np.linspace(0, F - 1, min(16, F)).round().astype(int)
    Y = A[idx].transpose(1, 0, 2).reshape(V, -1).astype(np.float64)
    seeds = [0]
    d = ((Y - Y[0]) ** 2).sum(1)
    for g in range(1, G):
        s = int(np.argmax(d)); seeds.append(s)
        d = np.minimum(d, ((Y - Y[s]) ** 2).sum(1))
    cent = Y[seeds].copy()
    for it in range(iters):
        dist = ((Y ** 2).sum(1)[:, None] - 2 * Y @ cent.T + (cent ** 2).sum(1)[None, :])
        lab = dist.argmin(1)
        for g in range(G):
            if np.any(lab == g):
                cent[g] = Y[lab == g].mean(0)
    return lab


class Sub:
    def __init__(self, A, T, ids):
        self.ids = ids
        loc = np.full(A.shape[1], -1, np.int64); loc[ids] = np.arange(len(ids))
        inside = np.all(loc[T.astype(np.int64)] >= 0, axis=1)
        Tg = loc[T.astype(np.int64)[inside]]
        self.fit = Fit(A[:, ids])
        self.mesh = Mesh(Tg.astype(np.uint32), len(ids))


def dct_series_bits(Qd, tau, nb=8):
    """integers of DCT-coded columns [3 tau, k]: class model per frequency band (nb bands
    of equal log width) per column"""
    total = 0.0
    Qd = np.atleast_2d(Qd)
    edges = np.unique(np.r_[0, np.round(np.geomspace(4, tau, nb)).astype(int)])
    for j in range(Qd.shape[1]):
        s = Qd[:, j].reshape(3, tau)
        for a, b in zip(edges[:-1], edges[1:]):
            total += class_bits(s[:, a:b]) - 8.0 + 2.0   # band model: 2 bits of side
        total += 8.0
    return total


def lag_series_bits(Qb, tau, L):
    """as temporal_series_bits, with one more candidate per column: the residual against
    the value L frames earlier (the first L frames 2nd-order predicted); L sent once"""
    total = 0.0
    Qb = np.atleast_2d(Qb)
    for j in range(Qb.shape[1]):
        s = Qb[:, j].reshape(3, tau).astype(np.int64)
        r1 = np.diff(s, axis=1, prepend=0)
        r2 = s.copy(); r2[:, 2:] = s[:, 2:] - 2 * s[:, 1:-1] + s[:, :-2]; r2[:, 1] = s[:, 1] - s[:, 0]
        rl = r2.copy(); rl[:, L:] = s[:, L:] - s[:, :-L]
        total += min(class_bits(r) for r in (s, r1, r2, rl))
    return total + 16.0


class Setup:
    """one data set, one grouping (labels given, or k-means with G groups)"""
    def __init__(self, name, G=None, labels=None, frames=None):
        A, T = load(name)
        if frames is not None:
            A = np.ascontiguousarray(A[frames[0]:frames[1]])
        self.name, self.A, self.T = name, A, T
        F, V, _ = A.shape
        self.F, self.V = F, V
        self.met = Metrics(A, T)
        if labels is None:
            labels = kmeans_groups(A, G) if G and G > 1 else np.zeros(V, np.int64)
        self.lab = np.asarray(labels, np.int64)
        gs = [g for g in np.unique(self.lab)]
        self.subs = [Sub(A, T, np.flatnonzero(self.lab == g)) for g in gs]
        self.lab_bits = entropy_bits(self.lab) if len(gs) > 1 else 0.0
        self._glob = None

    @property
    def glob(self):
        if self._glob is None:
            self._glob = Fit(self.A) if len(self.subs) > 1 else self.subs[0].fit
        return self._glob

    def frames_of(self, X):
        V, F = self.V, self.F
        return np.ascontiguousarray(np.transpose(X.reshape(V, 3, F), (2, 0, 1)), dtype=np.float32)

    # ------------------------------------------------------------------ variants
    def run(self, D, variant='base', keep=64.0, **kw):
        F, V = self.F, self.V
        X = np.zeros((V, 3 * F))
        bits = dict(coef=0.0, basis=0.0, mean=0.0, labels=self.lab_bits, shared=0.0)
        ks = []
        U = None
        if variant == 'two':   # a shared basis U0 of the top r0 one-group components
            g = self.glob
            r0 = kw.get('r0', 6)
            S_U = g.S[:r0]
            QU = round_half_away(g.W[:, :r0] * S_U / D)
            U0 = QU * (D / S_U)
            U0pinv = np.linalg.pinv(U0)
            bits['shared'] += temporal_series_bits(QU, F)
        if variant in ('union', 'resid'):
            g = self.glob
            ku = kw.get('ku', 4.0)
            r = max(1, g.k_for_step(D, ku))
            if 'rfrac' in kw:   # rank: a fraction of the groups' total rank at this step
                r = min(r, max(1, int(round(kw['rfrac'] * sum(sb.fit.k_for_step(D, keep) for sb in self.subs)))))
            S_U = g.S[:r]
            QU = round_half_away(g.W[:, :r] * S_U / D)
            U = QU * (D / S_U)                     # decoded shared basis [3F, r]
            Upinv = np.linalg.pinv(U)              # r x 3F
            bits['shared'] += temporal_series_bits(QU, F)
            if kw.get('mu', False):
                qmg = round_half_away(g.m / (D / np.sqrt(V)))
                mg = qmg * (D / np.sqrt(V))
                bits['shared'] += temporal_series_bits(qmg[:, None], F)
        for s in self.subs:
            f = s.fit
            Vg = f.V
            Dm = D * kw.get('bfm', 1.0) / np.sqrt(Vg)   # bfm: a coarser mean step too
            if variant == 'union' and kw.get('mu', False):
                a = Upinv @ (f.m - mg)
                qa = round_half_away(a / Dm)
                m = mg + U @ (qa * Dm)
                bits['mean'] += class_bits(qa)
            elif variant == 'dct':
                c, f0 = kw.get('c', 1.0), kw.get('f0', 1.0)
                m, mb = self._dct_code(f.m[:, None], np.array([np.sqrt(Vg)]), D, c, f0)
                m = m[:, 0]; bits['mean'] += mb
            else:
                qm = round_half_away(f.m / Dm)
                m = qm * Dm
                bits['mean'] += (lag_series_bits(qm[:, None], F, kw['lag']) if 'lag' in kw
                                 else temporal_series_bits(qm[:, None], F))
            if variant == 'two':
                C0 = (f.X - m) @ U0pinv.T
                Q0 = round_half_away(C0 / D).astype(np.int64)
                cb0, _ = coeff_bits(Q0, s.mesh)
                bits['coef'] += cb0
                m_eff = m + (Q0 * D) @ U0.T          # V_g x 3F
                Xr = f.X - m_eff
                ev, Wr = np.linalg.eigh(Xr.T @ Xr)
                o = np.argsort(ev)[::-1]; ev = np.maximum(ev[o], 0); Wr = Wr[:, o]
                Sr = np.sqrt(ev)
                k = int((Sr ** 2 / Vg > keep * D * D / 12.0).sum())
                Qw = round_half_away(Wr[:, :k] * Sr[:k] / D)
                Wq = Qw * (D / np.maximum(Sr[:k], 1e-300))
                bits['basis'] += temporal_series_bits(Qw, F)
                C = np.linalg.lstsq(Wq, Xr.T, rcond=None)[0].T if k > 0 else np.zeros((Vg, 0))
                Q = round_half_away(C / D).astype(np.int64)
                cb, _ = coeff_bits(Q, s.mesh)
                bits['coef'] += cb
                X[s.ids] = m_eff + (Q * D) @ Wq.T
                ks.append(k)
                continue
            if variant == 'union':
                Y = (f.X - m) @ Upinv.T            # Vg x r, coordinates in U
                G_ = Y.T @ Y
                ev, R = np.linalg.eigh(G_)
                o = np.argsort(ev)[::-1]; ev = np.maximum(ev[o], 0); R = R[:, o]
                Sg = np.sqrt(ev)
                k = int((Sg ** 2 / Vg > keep * D * D / 12.0).sum())
                QR = round_half_away(R[:, :k] * Sg[:k] / D)
                Wq = U @ (QR * (D / np.maximum(Sg[:k], 1e-300)))
                bits['basis'] += sum(class_bits(QR[:, j]) for j in range(k))
            else:
                if 'keepv' in kw:   # a keep factor per group: kc * 3 tau / V_g (a column's basis costs 3 tau values)
                    k = f.k_for_step(D, kw['keepv'] * 3.0 * F / Vg)
                else:
                    k = f.k_for_step(D, keep)
                W = f.W[:, :k]; S = f.S[:k]
                if variant == 'resid':
                    P = Upinv @ (W * S)             # r x k
                    QR = round_half_away(P / D)
                    E = W * S - U @ (QR * D)
                    QE = round_half_away(E / D)
                    Wq = (U @ (QR * D) + QE * D) / np.maximum(S, 1e-300)
                    bits['basis'] += sum(class_bits(QR[:, j]) for j in range(k)) + temporal_series_bits(QE, F)
                elif variant == 'dct':
                    Wq, bb = self._dct_code(W, S, D, kw.get('c', 1.0), kw.get('f0', 1.0))
                    bits['basis'] += bb
                elif kw.get('oracle'):     # the ceiling: float basis and mean, sent for free
                    Wq = W; m = f.m
                    bits['mean'] = 0.0
                else:
                    bf = kw.get('bf', 1.0)
                    if 'bfs' in kw and k > 0:   # a factor per column growing with S_j: (S_j / S_last)^beta, clipped to [bf, cmax]
                        beta, cmax = kw['bfs']
                        bf = np.clip(bf * (S / S[-1]) ** beta, bf, cmax)
                    Qw = round_half_away(W * S / (D * bf))
                    Wq = Qw * (D * bf / np.maximum(S, 1e-300))
                    bits['basis'] += (lag_series_bits(Qw, F, kw['lag']) if 'lag' in kw
                                      else temporal_series_bits(Qw, F))
            Xc = f.X - m
            C = np.linalg.lstsq(Wq, Xc.T, rcond=None)[0].T if k > 0 else np.zeros((Vg, 0))
            Q = round_half_away(C / D).astype(np.int64)
            cb, _ = coeff_bits(Q, s.mesh)
            bits['coef'] += cb
            X[s.ids] = m + (Q * D) @ Wq.T
            ks.append(k)
        B = self.frames_of(X)
        r = self.met(B)
        tot = sum(bits.values())
        r.update(D=D, bits=bits, bpvf=tot / (V * F), ks=ks, r=(U.shape[1] if U is not None else 0))
        return r

    def _dct_code(self, W, S, D, c, f0):
        """columns W [3F, k] with scales S: DCT-II (orthonormal) per axis along time,
        step D/S (coarser by c above frequency f0*F)"""
        F = self.F
        k = W.shape[1]
        out = np.zeros_like(W); bits = 0.0
        steps = np.full(F, 1.0); steps[int(round(f0 * F)):] = c
        for j in range(k):
            s = (W[:, j] * S[j]).reshape(3, F)
            d = sfft.dct(s, type=2, norm='ortho', axis=1)
            q = round_half_away(d / (D * steps))
            rec = sfft.idct(q * D * steps, type=2, norm='ortho', axis=1)
            out[:, j] = rec.ravel() / max(S[j], 1e-300)
            bits += dct_series_bits(q.ravel()[:, None], F)
        return out, bits


def sted_crossing(setup, variant, target=0.01, D_start=None, log=None, crit='sted', **kw):
    """rate at STED == target: secant in log-log on D, then log-log interpolation of
    (rate, normals) between the two bracketing evaluations"""
    pts = []
    D = D_start
    for it in range(7):
        r = setup.run(D, variant, **kw)
        pts.append(r)
        if log:
            log(f'  {variant} {kw} D {D:.5g} bpvf {r["bpvf"]:.4f} sted {r["sted"]:.5f} kg {r["kg"]:.4f} '
                f'n {r["nmean"]:.2f}/{r["np95"]:.2f} k {r["ks"]} r {r["r"]}')
        lo = [p for p in pts if p[crit] <= target]
        hi = [p for p in pts if p[crit] > target]
        if lo and hi:
            a = max(lo, key=lambda p: p[crit]); b = min(hi, key=lambda p: p[crit])
            if abs(np.log(a[crit] / b[crit])) < 0.12 or it >= 5:
                break
            # next: secant between bracket
            t = np.log(target / a[crit]) / np.log(b[crit] / a[crit])
            D = float(np.exp(np.log(a['D']) + t * np.log(b['D'] / a['D'])))
        else:
            p = pts[-1]
            # STED roughly proportional to D; overshoot a little to bracket
            fac = target / p[crit]
            D = p['D'] * (fac * (0.93 if fac < 1 else 1.07))
    lo = [p for p in pts if p[crit] <= target]; hi = [p for p in pts if p[crit] > target]
    if not (lo and hi):
        return None, pts
    a = max(lo, key=lambda p: p[crit]); b = min(hi, key=lambda p: p[crit])
    t = np.log(target / a[crit]) / np.log(b[crit] / a[crit])
    out = dict(D=float(np.exp(np.log(a['D']) + t * np.log(b['D'] / a['D']))))
    for key in ('bpvf', 'nmean', 'np95', 'kg'):
        out[key] = float(np.exp(np.log(a[key]) + t * np.log(b[key] / a[key])))
    out['bits'] = {kk: float(np.exp(np.log(max(a['bits'][kk], 1e-9)) + t * np.log(max(b['bits'][kk], 1e-9) / max(a['bits'][kk], 1e-9))))
                   / (setup.V * setup.F) for kk in a['bits']}
    out['ks'] = a['ks']; out['r'] = a['r']
    return out, pts
