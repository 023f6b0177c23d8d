"""Where the current coder's bits go (best array_codec.c predictor, its model): the
beam is a structured 81 x 7 x 7 grid (id = i + 81 j + 567 k, i along the 200 mm
length, i = 0 the clamped end); bits per value by distance from the clamp, surface vs
interior, component, and frame.  Usage: python where_bits.py [ARRAYS...]"""
import os, sys
import numpy as np
from proto import grid, Mesh, predict, streams_order, baseline_bits
HERE = os.path.dirname(os.path.abspath(__file__))
z = np.load(os.path.join(HERE, "beam.npz"))
mesh = Mesh(z["hexes"], z["points"].shape[1])
ids = np.arange(3969); I, J, K = ids % 81, (ids // 81) % 7, ids // 567
assert (z["hexes"][0] == [0, 1, 82, 81, 567, 568, 649, 648]).all()
surf = (J == 0) | (J == 6) | (K == 0) | (K == 6)
for name in sys.argv[1:] or ["S", "E", "RF", "ERROR"]:
    a = z["a_" + name]
    for rel in (1e-3, 1e-5):
        G = grid(a, rel)[0]
        best = None
        for p in range(4, 8):
            X, P = predict(G, mesh, p)
            key, res, stream = streams_order(X - P)
            tot, per = baseline_bits(res, stream)
            if best is None or tot < best[0]:
                best = (tot, p, key, per)
        tot, p, key, per = best
        F, V, C = a.shape
        B = np.empty(F * C * V); B[key] = per
        B = B.reshape(F, C, V)                   # position order
        vid = mesh.order                         # position -> vertex id
        Bv = np.zeros((F, C, V)); Bv[:, :, vid] = B
        tot = Bv.sum()
        near = I < 5
        print(f"{name} {rel:g} pred {p}: {tot / a.size:.3f} b/v; share of bits: clamp i<5 "
              f"({near.mean():.1%} of vertices) {Bv[:, :, near].sum() / tot:.1%}, surface "
              f"({surf.mean():.1%}) {Bv[:, :, surf].sum() / tot:.1%}; per component "
              + " ".join(f"{Bv[:, c].sum() / (F * V):.2f}" for c in range(C))
              + "; per frame (0,1,5,10,20,39) " + " ".join(f"{Bv[f].sum() / (C * V):.2f}" for f in (0, 1, 5, 10, 20, 39)))
