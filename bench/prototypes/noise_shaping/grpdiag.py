import sys, json, numpy as np
from core import *
import methods as M
from groups import kmeans_groups, Sub
name, G, dr = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
A, T = load(name); F, V, _ = A.shape
lab = kmeans_groups(A, G)
subs = [Sub(A, T, np.flatnonzero(lab == g)) for g in range(G)]
D0 = json.load(open(f'grp_{name}_{G}.json'))['_info']['D0_onegroup']; D = D0 * dr
met = Metrics(A, T)
tot_side = tot_coef = 0
Xb = np.zeros((V, 3 * F)); Xh = np.zeros((V, 3 * F)); hb = 0
for s in subs:
    m, Wq, C, side = s.ctx.model(D)
    Q = round_half_away(C / D).astype(np.int64)
    cb = coeff_bits(Q, s.mesh)[0]
    tot_side += side; tot_coef += cb
    Xb[s.ids] = s.fit.recon(m, Wq, Q * D)
    Xr, b, info = M.hp2(s.ctx, D, geom='dec', j0=3, cap=3.0, anchor_frac=0.05)
    Xh[s.ids] = Xr; hb += b - side
print(f'{name} G={G} D={dr} D0: side (basis+mean) {tot_side/(V*F):.3f} bpvf, coefficients {tot_coef/(V*F):.3f} bpvf; hp2 coefficients {hb/(V*F):.3f}')
# border vertices: an edge to another group
mesh = Mesh(T, V)
E = mesh.E
cross = lab[E[:, 0]] != lab[E[:, 1]]
border = np.zeros(V, bool); border[E[cross].ravel()] = True
N0 = met.N0
for lab_, X in (('baseline', Xb), ('hp2', Xh)):
    B = np.ascontiguousarray(np.transpose(X.reshape(V, 3, F), (2, 0, 1)), dtype=np.float32)
    N1 = normals(B.astype(np.float64), T)
    ang = np.degrees(np.arccos(np.clip((N0 * N1).sum(2), -1, 1)))
    print(f'  {lab_:8s} normal error mean: border vertices ({border.mean()*100:.1f} %) {ang[:, border].mean():.2f}, interior {ang[:, ~border].mean():.2f}; STED {met(B)["sted"]:.4f}')
