#!/usr/bin/env python3
"""Checks connproto.traverse against the C stm__conn_trav_order (ctool/travdump, linked
against the repository's build/libstm/libstm.a) and reports the C stream sizes of encoding
2 (input order) and encoding 3 (traversal order), for the meshes as given and shuffled."""
import subprocess
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import connproto as cp  # noqa: E402


def run(tris, V):
    inp = "%d %d\n" % (V, len(tris)) + "\n".join("%d %d %d" % tuple(t) for t in tris) + "\n"
    o = subprocess.run([os.path.join(os.path.dirname(os.path.abspath(__file__)), "ctool", "travdump")], input=inp, capture_output=True,
                       text=True, check=True).stdout.split("\n")
    T = len(tris)
    b2, _ = map(int, o[0].split())
    rows = np.array([list(map(int, l.split())) for l in o[1:1 + T]])
    vorder = np.array([int(l) for l in o[1 + T:1 + T + V]])
    b3 = int(o[1 + T + V])
    return b2, b3, rows, vorder


for name in sys.argv[1:]:
    for shuffle in (False, True):
        tris, V = cp.load(name)
        if shuffle:
            rng = np.random.default_rng(1)
            tris = rng.permutation(V)[tris]
            tris = tris[rng.permutation(len(tris))]
            r = rng.integers(0, 3, len(tris))
            tris = np.stack([tris[np.arange(len(tris)), (r + k) % 3] for k in range(3)], 1)
        T = len(tris)
        b2, b3, rows, vorder = run(tris, V)
        order, rot, parent = cp.traverse(tris)
        same_order = bool(np.array_equal(rows[:, 0], np.array(order)))
        # C stored triangles in new ids -> old ids
        c_old = vorder[rows[:, 1:]]
        py = np.array([[int(tris[t][(k + rr) % 3]) for k in range(3)] for t, rr in zip(order, rot)])
        same_tris = bool(np.array_equal(c_old, py))
        print("%-13s %-8s T=%5d enc2 %6d B = %5.2f b/t  enc3(trav) %5d B = %4.2f b/t  "
              "same cell order %s  same rotations %s" % (
                  name, "shuffled" if shuffle else "as is", T, b2, 8 * b2 / T, b3, 8 * b3 / T,
                  same_order, same_tris), flush=True)
