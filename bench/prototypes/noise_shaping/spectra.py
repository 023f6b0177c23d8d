"""error spectra on the cotangent-Laplacian eigenbasis of the average shape (chicken or
vellum-cloth: dense eigendecomposition of a ~3000-vertex mesh)"""
import sys, numpy as np, scipy.sparse as sp
from core import *
import methods as M
name = sys.argv[1]; Drel = float(sys.argv[2]) if len(sys.argv) > 2 else 0.125
A, T = load(name); F, V, _ = A.shape
mesh = Mesh(T, V); fit = Fit(A); met = Metrics(A, T); ctx = M.Ctx(fit, mesh, met)
Xavg = fit.X.reshape(V, 3, F).mean(2)
W = mesh.cot_laplacian(Xavg)
W.data = np.maximum(W.data, 0)
d = np.asarray(W.sum(1)).ravel()
Lc = (sp.diags(d) - W).toarray()
t = mesh.T; p = Xavg[t]
ar = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
mass = np.bincount(t.ravel(), np.repeat(ar / 3, 3), V) + 1e-12
mh = 1 / np.sqrt(mass)
ev, U = np.linalg.eigh(mh[:, None] * Lc * mh[None, :])
nb = 8
bands = np.array_split(np.arange(V), nb)
def spec(E):  # energy per band, mass-weighted
    Y = U.T @ (np.sqrt(mass)[:, None] * E)
    e = (Y ** 2).sum(1)
    return np.array([e[b].sum() for b in bands])
D0 = None
lo, hi = 1e-6, 10.0
for it in range(40):
    D = np.sqrt(lo * hi); m, Wq, C, side = fit.quantized_model(D)
    Xr = fit.recon(m, Wq, round_half_away(C / D) * D)
    kg = 100 * np.sqrt(((Xr - fit.X) ** 2).sum()) / met.kg_den
    if abs(kg - 0.5) < 0.002: break
    if kg > 0.5: hi = D
    else: lo = D
D = D * Drel
m, Wq, C, side = ctx.model(D)
print(f'{name}: D = {Drel} D0, k = {C.shape[1]}; bands of {V//nb} eigenvectors each, low to high frequency')
print('eigenvalue band edges:', ' '.join(f'{ev[b[-1]]:.3g}' for b in bands))
print('signal, component 0      :', ' '.join(f'{x:.3g}' for x in spec(C[:, :1]) / spec(C[:, :1]).sum()))
print('signal, components 1..k-1:', ' '.join(f'{x:.3g}' for x in spec(C[:, 1:]) / spec(C[:, 1:]).sum()))
# per-band signal-to-noise of the motion components at this step
Eb = None
rows = []
for label, fn, kw in (('baseline', M.baseline, {}), ('filt_cot2', M.decoder_filter, dict(taps=2, kind='cot')),
                      ('hpc_b1_a2_fps', M.highpass, dict(beta=1.0, anchor_frac=0.02, kind='cot', fps=True)),
                      ('hp_b1_a10 (uniform)', M.highpass, dict(beta=1.0, anchor_frac=0.10)),
                      ('nfc_0.9', M.noise_feedback, dict(beta=0.9, kind='cot')),
                      ('rdoc_mu1', M.rdo_round, dict(mu=1.0, kind='cot'))):
    Xr, bits, info = fn(ctx, D, **kw)
    # coefficient-space error: project the trajectory error on the decoded basis
    E = np.linalg.lstsq(Wq, (Xr - fit.X).T, rcond=None)[0].T
    s = spec(E)
    if Eb is None: Eb = s.sum(); sb = s
    r = met(fit.to_frames(Xr))
    print(f'{label:20s} bpvf {bits/(V*F):.3f} KG {r["kg"]:.4f} STED {r["sted"]:.4f} n {r["nmean"]:.2f}/{r["np95"]:.2f} | '
          'error energy per band / baseline total:', ' '.join(f'{x:.3f}' for x in s / Eb))
sig = spec(C[:, 1:]) / (C.shape[1] - 1)
print('motion-signal energy per band / baseline noise energy per band (SNR per band):',
      ' '.join(f'{x:.3g}' for x in spec(C[:, 1:]) / sb))
# rates at equal D: the integers' spread
Q = round_half_away(C / D)
res_par = Q - round_half_away(mesh.P_par @ Q)
Scot = M.cot_smooth(mesh, Xavg)
dl = round_half_away(((sp.identity(V) - Scot) @ C) / D)
print(f'rms of the integers at this D: parallelogram residual {np.sqrt((res_par**2).mean()):.2f}, '
      f'cot-Laplacian delta {np.sqrt((dl**2).mean()):.2f}, uniform-Laplacian delta '
      f'{np.sqrt((round_half_away(((sp.identity(V) - mesh.S) @ C) / D)**2).mean()):.2f}')
