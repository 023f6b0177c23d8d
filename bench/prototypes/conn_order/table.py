#!/usr/bin/env python3
"""Per-mesh table from results.json (connproto.py's output)."""
import json
import os
import math

ENC2 = {"bone": 9.00, "chicken": 16.28, "cow": 12.24, "horse-gallop": 10.76,
        "robot-dance": 10.80, "samba": 17.54, "vellum-cloth": 24.55}
ENC3 = {"bone": 1.66, "chicken": 2.15, "cow": 1.84, "horse-gallop": 1.71,
        "robot-dance": 1.99, "samba": 1.75, "vellum-cloth": 1.85}  # docs (C coder)
FILE_KEPT = {"bone": 15946, "chicken": 62817, "cow": 60276, "horse-gallop": 46611,
             "robot-dance": 15568, "samba": 102452, "vellum-cloth": 27499}

R = json.load(open(os.path.join(os.environ.get("CONN_OUT", "/tmp"), "results.json")))


def parts(r, scheme):
    b = r["bits"]
    if scheme == "D":  # cells (+ rotation) first in input order, then ids by first appearance
        cells = min((b["C4_input_edges"] + min(b["R5_new_corner"], b["R6_edge_or_new"]), "C4"),
                    (b["C6_input_chain"] + min(b["R5_new_corner"], b["R6c6_edge_or_new"]), "C6"),
                    (b["C8_chain_seen"] + min(b["R5_new_corner"], b["R6c8_edge_or_new"]), "C8"))
        rot = {"C4": min(b["R5_new_corner"], b["R6_edge_or_new"]),
               "C6": min(b["R5_new_corner"], b["R6c6_edge_or_new"]),
               "C8": min(b["R5_new_corner"], b["R6c8_edge_or_new"])}[cells[1]]
        cells = (cells[0] - rot, cells[1])
        vert = min(b["V3r_input_fa_ranked"], b["V3rp_input_fa_ranked_par"])
    else:  # "B": ids first in traversal order, then cells in input order
        cells = min((b["C4_input_edges"], "C4"), (b["C6_input_chain"], "C6"),
                    (b["C5_input_edges_minid"], "C5"), (b["C7_chain_minid"], "C7"))
        rot = min(b["R5_new_corner"], b["R6_edge_or_new"], b["R6c6_edge_or_new"],
                  b["R1_min_input_id"], b["R3_min_input_id_ctx"])
        vert = min(b["V2r_trav_nb_ranked"], b["V2rp_trav_nb_ranked_par"])
    return vert, cells[0], rot, cells[1]


def fixed(r):
    """one design, two modes (a flag): C6 or C8 cells, R6 rotations, V3r ids"""
    b = r["bits"]
    d = min(b["C6_input_chain"] + b["R6c6_edge_or_new"],
            b["C8_chain_seen"] + b["R6c8_edge_or_new"]) + b["V3r_input_fa_ranked"]
    bb = b["V2rp_trav_nb_ranked_par"] + b["C7_chain_minid"] + b["R6c6_edge_or_new"]
    return d, bb


print("| mesh | T | enc. 2 | enc. 3 (C; proto) | scheme | vertex perm | cell perm | rotation | total | vs enc. 2 | fixed D (C6|C8+R6+V3r) / fixed B (V2rp+C7+R6) | lower bound log2(V!)+log2(T!) (+log2 3 rot) | perm+rot measured / bound | file kept -> est. |")
print("|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for r in R:
    m = r["mesh"]
    T = r["T"]
    best = None
    for sc in ("D", "B"):
        v, c, ro, cn = parts(r, sc)
        tot = v + c + ro
        if best is None or tot < best[0]:
            best = (tot, sc, v, c, ro, cn)
    tot, sc, v, c, ro, cn = best
    total = ENC3[m] + tot
    fd, fb = fixed(r)
    saved = (ENC2[m] - total) * T / 8
    print("| %s | %d | %.2f | %.2f; %.2f | %s (%s) | %.2f | %.2f | %.2f | **%.2f** | %+.2f (%+.0f %%) | %.2f / %.2f | %.2f (%.2f) | %.2f | %d -> %d B (%+.1f %%) |" % (
        m, T, ENC2[m], ENC3[m], r["enc3_proto"], sc, cn, v, c, ro, total,
        total - ENC2[m], 100 * (total - ENC2[m]) / ENC2[m],
        ENC3[m] + fd, ENC3[m] + fb, r["lb"], r["lb"] + math.log2(3),
        tot / (r["lb"] + math.log2(3)), FILE_KEPT[m], FILE_KEPT[m] - saved,
        -100 * saved / FILE_KEPT[m]))
