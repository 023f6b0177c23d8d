"""groups.py NAME G method[,method...]: the model with k-means vertex groups (as the codec's
traj_groups: trajectories subsampled to 16 frames, farthest-first seeds, 10 Lloyd
iterations), every group its own PCA, prediction / Laplacian inside the group only.
Tests whether a method's gain survives the group borders (seams of low-frequency error)."""
import sys, os, json, time
import numpy as np
from core import load, Mesh, Fit, Metrics, round_half_away, entropy_bits
import methods as M
from run import METHODS


def kmeans_groups(A, G, iters=10):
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
    """one group: its vertices, its triangles (those with all corners inside), Fit, Mesh"""
    def __init__(self, A, T, ids):
        self.ids = ids
        loc = np.full(A.shape[1], -1, np.int64); loc[ids] = np.arange(len(ids))
        inside = np.all(loc[T.astype(np.int64)] >= 0, axis=1)
        Tg = loc[T.astype(np.int64)[inside]]
        self.fit = Fit(A[:, ids])
        self.mesh = Mesh(Tg.astype(np.uint32), len(ids))
        self.ctx = M.Ctx(self.fit, self.mesh, None)


def main():
    name, G, which = sys.argv[1], int(sys.argv[2]), sys.argv[3].split(',')
    grid = [float(x) for x in os.environ.get('DREL', '1,0.5,0.25,0.125,0.0625,0.03125').split(',')]
    A, T = load(name); F, V, _ = A.shape
    met = Metrics(A, T)
    lab = kmeans_groups(A, G) if G > 1 else np.zeros(V, np.int64)
    subs = [Sub(A, T, np.flatnonzero(lab == g)) for g in range(G) if np.any(lab == g)]
    lab_bits = entropy_bits(lab) if G > 1 else 0.0   # upper bound on the labels' cost
    if os.path.exists(f'ext_{name}.json'):
        D0 = json.load(open(f'ext_{name}.json'))['_info']['D0']
    else:   # the one-group step of KG 0.5 % (bisection as in run.py)
        fit = Fit(A); lo, hi = 1e-6, 10.0
        for it in range(40):
            D = np.sqrt(lo * hi); m, Wq, C, side = fit.quantized_model(D)
            kg = 100 * np.sqrt(((fit.recon(m, Wq, round_half_away(C / D) * D) - fit.X) ** 2).sum()) / met.kg_den
            if abs(kg - 0.5) < 0.002: break
            if kg > 0.5: hi = D
            else: lo = D
        D0 = float(D); del fit
    out_path = f'grp_{name}_{G}.json'
    res = json.load(open(out_path)) if os.path.exists(out_path) else {}
    res['_info'] = dict(V=V, F=F, G=G, sizes=[len(s.ids) for s in subs], D0_onegroup=D0, lab_bits=lab_bits)
    print(name, 'groups', [len(s.ids) for s in subs], flush=True)
    for mn in which:
        fn, kw = METHODS[mn]
        rows = []
        for dr in grid:
            D = D0 * dr
            X = np.zeros((V, 3 * F)); bits = lab_bits; ks = []
            for s in subs:
                Xr, b, info = fn(s.ctx, D, **kw)
                X[s.ids] = Xr; bits += b; ks.append(info['k'])
            B = np.ascontiguousarray(np.transpose(X.reshape(V, 3, F), (2, 0, 1)), dtype=np.float32)
            r = met(B); r.update(D_rel=dr, D=D, bpvf=bits / (V * F), k=int(np.mean(ks)))
            rows.append(r)
            print(f' {mn:14s} D/D0 {dr:.4f} bpvf {r["bpvf"]:.4f} kg {r["kg"]:.4f} sted {r["sted"]:.4f} '
                  f'n {r["nmean"]:.2f}/{r["np95"]:.2f}', flush=True)
        res[mn] = rows
        json.dump(res, open(out_path, 'w'), indent=1)


if __name__ == '__main__':
    main()
