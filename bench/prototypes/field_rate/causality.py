"""Checks that the predictions and contexts the estimates use are causal: for random
positions (f0, c0, p0) in coding order (frame, component, mesh position), every value
from that one on is replaced by noise, and the predictions of every value up to and
including (f0, c0, p0), and the contexts (mixing.contexts) of those values, must not
change.  Covers the best array_codec.c mesh predictor's residuals (predict), and
adaptive.py's backward-adaptive choice.  Usage: python causality.py"""
import numpy as np
from proto import grid, predict
from adaptive import adaptive, mesh, z
from mixing import contexts

rng = np.random.default_rng(1)
a = z["a_S"]
G = grid(a, 1e-3)[0]
X = G[:, mesh.order]
F, V, C = X.shape
bad = 0
for trial in range(6):
    f0, c0, p0 = int(rng.integers(1, F)), int(rng.integers(0, C)), int(rng.integers(0, V))
    later = np.zeros(X.shape, bool)
    later[f0 + 1:] = True; later[f0, :, c0 + 1:] = True; later[f0, p0:, c0] = True
    Xn = np.where(later, rng.integers(-1000, 1000, X.shape), X)
    Gn = np.empty_like(G); Gn[:, mesh.order] = Xn
    keep = ~later; keep[f0, p0, c0] = True                 # its own prediction too
    for p in range(4, 8):
        P = X - np.subtract(*predict(G, mesh, p)); Pn = Xn - np.subtract(*predict(Gn, mesh, p))
        bad += int((P[keep] != Pn[keep]).sum())
    Ra = adaptive(X, 0.9, False); Rn = adaptive(Xn, 0.9, False)
    bad += int(((X - Ra)[keep] != (Xn - Rn)[keep]).sum())
    # contexts of the values up to and including (f0, c0, p0), from the residuals
    Rb = np.subtract(*predict(G, mesh, 6)); Rbn = np.subtract(*predict(Gn, mesh, 6))
    c1 = contexts(Rb); c2 = contexts(np.where(keep, Rb, Rbn))
    # compare contexts of kept values (coding order flat arrays: same key)
    from proto import streams_order
    key = streams_order(Rb)[0]
    kflat = np.transpose(keep, (0, 2, 1)).ravel()[key]
    for u, v in zip(c1[2:], c2[2:]):
        bad += int((u[kflat] != v[kflat]).sum())
    print("trial", trial, (f0, c0, p0), "differences so far", bad, flush=True)
print("OK: causal" if bad == 0 else "NOT CAUSAL")
