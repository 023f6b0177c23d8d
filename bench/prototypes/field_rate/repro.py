"""Candidate 1: the current coder reproduced.  For every array and bound, the bits per
value of each of array_codec.c's 8 predictors with its residual model, the predictor the
C would choose (its estimate: 0.2 per zero, 8 + class otherwise), and pystm's real bits
(real.json).  Writes repro.json.  Usage: python repro.py"""
import json, os, sys
import numpy as np
from proto import grid, Mesh, predict, streams_order, baseline_bits
HERE = os.path.dirname(os.path.abspath(__file__))
z = np.load(os.path.join(HERE, "beam.npz"))
mesh = Mesh(z["hexes"], z["points"].shape[1])
real = json.load(open(os.path.join(HERE, "real.json")))
out = {}
names = sys.argv[1:] or ["S", "E", "RF", "ERROR", "U", "VELO"]
for name in names:
    a = z["a_" + name]
    for rel in (1e-3, 1e-5):
        G, step, bound, e = grid(a, rel)
        bits, est = [], []
        for p in range(8):
            X, P = predict(G, mesh, p)
            R = X - P
            _, res, stream = streams_order(R)
            tot, _ = baseline_bits(res, stream)
            bits.append(tot / a.size)
            mag = np.abs(res)
            est.append(float(np.where(mag == 0, 0.2, 8 + np.floor(np.log2(np.maximum(mag, 1)))).sum()))
        pc = int(np.argmin(est))
        r = real[f"{name}@{rel:g}"]
        out[f"{name}@{rel:g}"] = {"per_predictor": bits, "c_choice": pc, "model_c_choice": bits[pc],
                                  "best": int(np.argmin(bits)), "libstm": r["libstm"], "sz3": r["sz3"],
                                  "grid_max_err_over_bound": e}
        print(name, rel, "pred bits", np.round(bits, 3), "C picks", pc, "-> %.3f" % bits[pc],
              "pystm %.3f" % r["libstm"], "ratio %.3f" % (bits[pc] / r["libstm"]), flush=True)
json.dump(out, open(os.path.join(HERE, "repro%s.json" % ("" if not sys.argv[1:] else "_" + "_".join(names))), "w"), indent=1)
