"""Candidates 3 and 5, the checks: (a) is E linear in S (E = M S, M 6x6 fitted over every
value; also per frame and cross-section), (b) mirror symmetry of the 7 x 7 cross-section,
(c) what sets the floor: distinct grid indices, the 6-digit printing quantum against the
grid step, the bits the current model spends at 1e-5 beyond those at 1e-3 against
log2(100) = 6.64 (a value whose residual is many steps wide costs log2(100) more when
the step is 100 times finer), and the oracle choice among adaptive.py's 21 predictions
(knowing the value; its side information not counted).  Usage: python floor.py"""
import os, json
import numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
z = np.load(os.path.join(HERE, "beam.npz"))
res = {}
S = z["a_S"].reshape(-1, 6); E = z["a_E"].reshape(-1, 6); rE = float(E.max() - E.min())
M = np.linalg.lstsq(S, E, rcond=None)[0]
r = E - S @ M
res["E_from_S_global_max_resid_over_rangeE"] = (np.abs(r).max(0) / rE).tolist()
res["E_from_S_global_rms_resid_over_rangeE"] = (np.sqrt((r ** 2).mean(0)) / rE).tolist()
ids = np.arange(3969); I, J, K = ids % 81, (ids // 81) % 7, ids // 567
worst = 0.0
for f in range(0, 40, 3):
    for i in range(0, 81, 5):
        m = I == i
        s = np.c_[z["a_S"][f, m], np.ones(m.sum())]; e = z["a_E"][f, m]
        rr = e - s @ np.linalg.lstsq(s, e, rcond=None)[0]
        worst = max(worst, float(np.abs(rr).max() / rE))
res["E_from_S_per_frame_and_section_max_resid_over_rangeE"] = worst
mj = I + 81 * (6 - J) + 567 * K; mk = I + 81 * J + 567 * (6 - K)
for name in ("S", "E", "RF", "ERROR"):
    a = z["a_" + name]; rng = float(a.max() - a.min())
    res[name + "_mirror_best_max_over_range"] = float(min(
        min(np.abs(a - a[:, m]).max(axis=(0, 1)).min(), np.abs(a + a[:, m]).max(axis=(0, 1)).min())
        for m in (mj, mk)) / rng)
rep = json.load(open(os.path.join(HERE, "repro.json")))
adapt = {}
for f in ("adaptive_S_E_RF_ERROR.json",):
    p = os.path.join(HERE, f)
    if os.path.exists(p):
        adapt.update(json.load(open(p)))
for name in ("S", "E", "RF", "ERROR"):
    a = z["a_" + name]; rng = float(a.max() - a.min())
    ax = np.abs(a[a != 0])
    quantum = 10.0 ** (np.floor(np.log10(ax)) - 5)     # 6 significant digits
    for rel in (1e-3, 1e-5):
        step = 2 * rel * rng
        g = np.rint(a / step)
        k = f"{name}@{rel:g}"
        res[k] = {"distinct_grid_values": int(len(np.unique(g))),
                  "distinct_per_frame_mean": float(np.mean([len(np.unique(g[f])) for f in range(40)])),
                  "values_per_frame": int(a[0].size),
                  "median_quantum_over_step": float(np.median(quantum) / step),
                  "frac_quantum_over_half_step": float((quantum > step / 2).mean()),
                  "max_quantum_over_step": float(quantum.max() / step),
                  "current_bits": rep[k]["model_c_choice"],
                  "oracle_choice_bits": adapt.get(k, {}).get("oracle (not achievable)")}
    res[name + "_bits_1e-5_minus_1e-3"] = rep[name + "@1e-05"]["model_c_choice"] - rep[name + "@0.001"]["model_c_choice"]
json.dump(res, open(os.path.join(HERE, "floor.json"), "w"), indent=1)
print(json.dumps(res, indent=1))
