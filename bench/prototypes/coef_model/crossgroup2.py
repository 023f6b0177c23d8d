"""As crossgroup.py, but honest side information: greedy selection (OMP) of at most K
earlier columns, each weight charged 24 bits and its index 10 bits; the weights are
quantized to 1/4096 of a unit (the prediction in integers)."""
import os, sys, numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from seqmodel import sequences, seq_cost
argv = sys.argv

def real_cost(c):
    return min(sum(seq_cost(c[a].astype(np.int64), o, False, 0) for a in range(3)) for o in range(3))

def groups_of(path):
    rec = np.fromfile(path, dtype=np.int32).reshape(-1, 8)
    hdr = rec[rec[:, 1] == 9]
    seqs = sequences(rec)
    pos = 0
    groups = []
    for g, kind, k, nv, sb, tau, _, _ in hdr:
        pos += 3
        cols = []
        for j in range(k):
            cols.append(np.array([seqs[pos + a][1] for a in range(3)]))
            pos += 3
        groups.append(cols)
    return groups

for path in argv[1:]:
    groups = groups_of(path)
    for K in (1, 2, 4, 8):
        base = new = 0.0
        prev = []
        used = 0
        for cols in groups:
            for c in cols:
                b = real_cost(c)
                base += b
                best = b
                if prev:
                    A = np.array(prev).T
                    x = c.reshape(-1).astype(float)
                    sel = []
                    r = x.copy()
                    for it in range(min(K, A.shape[1])):
                        scores = np.abs(A.T @ r) / (np.linalg.norm(A, axis=0) + 1e-12)
                        scores[sel] = -1
                        sel.append(int(np.argmax(scores)))
                        w, *_ = np.linalg.lstsq(A[:, sel], x, rcond=None)
                        r = x - A[:, sel] @ w
                        wq = np.round(w * 4096) / 4096
                        rr = np.rint(x - A[:, sel] @ wq).astype(np.int64).reshape(3, -1)
                        cost = real_cost(rr) + len(sel) * 34
                        if cost < best:
                            best = cost
                if best < b:
                    used += 1
                new += best
            for c in cols:
                prev.append(c.reshape(-1).astype(float))
        print(f"{path} K={K}: basis {base/8:.0f} B -> {new/8:.0f} B ({100*(new/base-1):+.1f} %), columns predicted {used}")
