"""The README's tables from the scripts' JSON outputs (run them first: see README).
Usage: python summary.py"""
import json, os
HERE = os.path.dirname(os.path.abspath(__file__))
J = lambda f: json.load(open(os.path.join(HERE, f)))
real, rep = J("real.json"), J("repro.json")
d = {}
for f in ("candidates_S_E_RF_ERROR.json", "explore_time.json", "interp_S_E_RF_ERROR.json",
          "lsblend_S_E_RF_ERROR.json", "ctx2_S_E_RF_ERROR.json", "combos_S_E.json",
          "mixing_S_E_RF_ERROR.json", "adaptive_S_E_RF_ERROR.json", "extra_S_E_ERROR.json"):
    for k, v in J(f).items():
        d.setdefault(k, {}).update({f.split("_")[0] + ":" + kk: vv for kk, vv in v.items()})
cols = [("current (model)", lambda r, k: rep[k]["model_c_choice"]),
        ("best of 8 per block", lambda r, k: min(rep[k]["per_predictor"])),
        ("temporal best", lambda r, k: min(r["explore:T2"], r["explore:T2+mesh"], r["explore:scale+mesh"])),
        ("interp best", lambda r, k: min(v for kk, v in r.items() if kk.startswith("interp:") and kk.endswith("ctx"))),
        ("LS blend", lambda r, k: r["lsblend:lsblend ctx"]),
        ("ctx", lambda r, k: r["candidates:ctx"]),
        ("xcomp / xarray", lambda r, k: min([r[x] for x in ("candidates:xcomp", "candidates:xarray") if x in r] or [float("nan")])),
        ("adaptive pred + ctx", lambda r, k: min(v for kk, v in r.items() if kk.startswith("adaptive:adapt"))),
        ("ctx+sign", lambda r, k: min(r["ctx2:mesh ctx+sign"], r["ctx2:mesh ctx6+sign"])),
        ("counts+mix (best)", lambda r, k: min(v for kk, v in r.items() if kk.startswith("mixing:counts"))),
        ("counts+mix, 6 levels or xcomp", lambda r, k: min([v for kk, v in r.items() if kk.startswith("extra:") and "counts" in kk] or [float("nan")])),
        ("oracle choice (not achievable)", lambda r, k: r["adaptive:oracle (not achievable)"])]
print("| array @ bound | libstm (pystm) | SZ3 | SZ3/3 | " + " | ".join(c for c, _ in cols) + " | best achievable / SZ3 |")
print("|" + "---|" * (5 + len(cols)))
for name in ("S", "E", "RF", "ERROR"):
    for rel in ("0.001", "1e-05"):
        k = f"{name}@{rel}"
        r = d[k]
        vals = [f(r, k) for _, f in cols]
        best = min(v for (c, _), v in zip(cols, vals) if "oracle" not in c and v == v)
        print(f"| {name} @ {rel} | {real[k]['libstm']:.3f} | {real[k]['sz3']:.3f} | {real[k]['sz3'] / 3:.3f} | "
              + " | ".join(f"{v:.3f}" for v in vals) + f" | {best:.3f} (1/{real[k]['sz3'] / best:.2f}) |")
print()
print("max error / bound, every value (grid check in proto.grid; libstm's from pystm):")
print(", ".join(f"{k}: grid {rep[k]['grid_max_err_over_bound']:.7f}, libstm {real[k]['libstm_max_error_over_bound']:.7f}"
                for k in rep if k.split("@")[0] in ("S", "E", "RF", "ERROR")))
