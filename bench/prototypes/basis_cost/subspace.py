"""subspace.py NAME...: how much the groups' temporal subspaces overlap, at the baseline's
D of STED 0.01 (var_NAME.json) with the real labels: the share of the groups' kept
energy (sum_g ||W_g S_g||^2 over kept columns) inside the top-r one-group subspace, and
the r needed so that what falls outside is below the groups' basis quantization noise
(sum_g k_g 3 tau D^2/12)."""
import os, sys, json
import numpy as np
from bmodel import Setup, Fit
out_dir = os.environ.get('BC_OUT', '/tmp/bc')
for name in sys.argv[1:]:
    D = json.load(open(f'{out_dir}/var_{name}.json'))['base']['sted']['D']
    S = Setup(name, labels=np.load(f'{out_dir}/labels_{name}.npy'))
    g = S.glob
    F = S.F
    WS = [sb.fit.W[:, :sb.fit.k_for_step(D, 64.0)] * sb.fit.S[:sb.fit.k_for_step(D, 64.0)] for sb in S.subs]
    ktot = sum(w.shape[1] for w in WS)
    E = sum(float((w ** 2).sum()) for w in WS)
    noise = ktot * 3 * F * D * D / 12.0
    M = np.hstack(WS)
    sv = np.linalg.svd(M, compute_uv=False)
    # rank of the stacked group bases (energy-weighted) above the noise of one basis column
    eff = int((sv ** 2 > 3 * F * D * D / 12.0).sum())
    rows = []
    for r in (8, 16, 32, 64, 128, 192, 256, 384):
        if r > g.W.shape[1]: break
        U = g.W[:, :r]
        out = sum(float(((w - U @ (U.T @ w)) ** 2).sum()) for w in WS)
        rows.append((r, 1 - out / E, out / noise))
    print(f'{name}: groups {len(S.subs)}, kept columns {ktot}, 3 tau = {3 * F}, '
          f'rank of [W_g S_g] above one column\'s noise: {eff}')
    print('   r | share inside top-r one-group subspace | outside / basis quantization noise')
    for r, share, ratio in rows:
        print(f'  {r:4d} | {share:.5f} | {ratio:.2f}')
