import sys, numpy as np, scipy.sparse as sp
from core import *
import methods as M
name = sys.argv[1]; Drel = float(sys.argv[2])
A, T = load(name); F, V, _ = A.shape
mesh = Mesh(T, V); fit = Fit(A)
import json
D0 = json.load(open(f'ext_{name}.json'))['_info']['D0'] if __import__('os').path.exists(f'ext_{name}.json') else json.load(open(f'res_{name}.json'))['_info']['D0']
D = D0 * Drel
m, Wq, C, side = fit.quantized_model(D)
Q = round_half_away(C / D).astype(np.int64)
Xavg = fit.X.reshape(V, 3, F).mean(2)
Sc = M.cot_smooth(mesh, Xavg)
rp = Q - round_half_away(mesh.P_par @ Q); ra = Q - round_half_away(mesh.P_avg @ Q)
dc = round_half_away(((sp.identity(V) - Sc) @ C) / D); du = round_half_away(((sp.identity(V) - mesh.S) @ C) / D)
print(f'{name} D={Drel} D0 k={C.shape[1]}: bits per coefficient (0th-order entropy) by column group')
for lab, sl in (('comp 0', slice(0, 1)), ('comp 1-4', slice(1, 5)), ('comp 5-19', slice(5, 20)), ('comp 20+', slice(20, None))):
    if sl.start >= C.shape[1]: continue
    f = lambda R: np.mean([entropy_bits(R[:, j]) / V for j in range(R.shape[1])[sl]])
    print(f'  {lab:10s} parallelogram {f(rp):.2f}  causal-average {f(ra):.2f}  none {f(Q):.2f}  | cot-Laplacian delta {f(dc):.2f}  uniform-Laplacian delta {f(du):.2f}')
