"""Combinations of what helped, ctx2.py's ctx+sign model throughout:
  percomp : the best array_codec.c mesh predictor (4..7) chosen per component (one
            header byte each) instead of per block
  xcomp   : candidates.py's cross-component residual prediction, then ctx+sign
  adapt   : adaptive.py (lam 0.9, per component), then ctx+sign
Usage: python combos.py [ARRAYS...]  writes combos_<arrays>.json"""
import os, sys, json
import numpy as np
from proto import grid, predict
from adaptive import adaptive, mesh, z
from candidates import best_mesh, xcomp
from ctx2 import ctx2_bits
HERE = os.path.dirname(os.path.abspath(__file__))

if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            R = best_mesh(G)[2]
            row = {"grid_max_err_over_bound": e, "mesh ctx+sign": ctx2_bits(R, True, False)}
            Rs = [np.subtract(*predict(G, mesh, p)) for p in range(4, 8)]
            C = a.shape[2]
            if C > 1:
                Rc = np.empty_like(R)
                for c in range(C):
                    costs = [ctx2_bits(Rp[..., c:c + 1], True, False) for Rp in Rs]
                    Rc[..., c] = Rs[int(np.argmin(costs))][..., c]
                row["percomp ctx+sign"] = ctx2_bits(Rc, True, False)
                row["xcomp ctx+sign"] = ctx2_bits(xcomp(R), True, False)
            row["adapt ctx+sign"] = ctx2_bits(adaptive(G[:, mesh.order], 0.9, False), True, False)
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "combos_%s.json" % "_".join(names)), "w"), indent=1)
