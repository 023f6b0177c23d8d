"""Could a group's basis columns be predicted from the earlier groups' decoded columns?
Proxy cost: sum log2(1 + 2|r|) over the column's 3 tau values, after the temporal
predictor of order o (min over o in 0..2), for the column as is and for its residual
after a least-squares projection on the span of all earlier groups' columns (rounded)."""
import os, sys, numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from seqmodel import sequences

def proxy(v):
    best = None
    for o in range(3):
        r = v.copy()
        if o == 1: r[:, 1:] = v[:, 1:] - v[:, :-1]
        if o == 2:
            r[:, 1] = v[:, 1] - v[:, 0]
            r[:, 2:] = v[:, 2:] - 2 * v[:, 1:-1] + v[:, :-2]
        c = np.log2(1 + 2 * np.abs(r)).sum()
        best = c if best is None else min(best, c)
    return best

if __name__ == "__main__":
  for path in sys.argv[1:]:
    rec = np.fromfile(path, dtype=np.int32).reshape(-1, 8)
    hdr = rec[rec[:, 1] == 9]
    seqs = sequences(rec)
    pos = 0
    groups = []
    for g, kind, k, nv, sb, tau, _, _ in hdr:
        mean = np.array([seqs[pos + a][1] for a in range(3)])
        pos += 3
        cols = []
        for j in range(k):
            cols.append(np.array([seqs[pos + a][1] for a in range(3)]))  # 3 x tau
            pos += 3
        groups.append((mean, cols))
    base = 0.0
    new = 0.0
    basis_prev = []
    for gi, (mean, cols) in enumerate(groups):
        for j, c in enumerate(cols):
            b = proxy(c)
            base += b
            best = b
            if basis_prev:
                A = np.array(basis_prev).T  # (3tau) x m
                x = c.reshape(-1).astype(float)
                coef, *_ = np.linalg.lstsq(A, x, rcond=None)
                r = np.rint(x - A @ coef).astype(np.int64).reshape(3, -1)
                best = min(b, proxy(r) + 16 * 4)  # 4 side values of 16 bits, rough
            new += best
        for c in cols:
            basis_prev.append(c.reshape(-1).astype(float) / max(1, np.abs(c).max()))
    print(f"{path}: basis proxy {base/8:.0f} B, with cross-group projection {new/8:.0f} B ({100*(new/base-1):+.1f} %)")
