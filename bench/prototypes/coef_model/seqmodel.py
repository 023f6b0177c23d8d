"""Prototype: the temporal sequences (mean axes, basis columns) of codec 3: predictors and models."""
import os, sys, numpy as np, numba as nb
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

@nb.njit(cache=True)
def code(P, N, i, bit, counts):
    q0 = P[i]
    c = -np.log2((q0 if bit == 0 else 4096 - q0) / 4096.0)
    if counts:
        n = N[i]
        rate = max(1.0 / (n + 1.5), 1.0 / 64)
        target = 4096.0 if bit == 0 else 0.0
        P[i] = min(max(q0 + (target - q0) * rate, 31.0), 4065.0)
        N[i] = n + 1
    else:
        if bit == 0:
            P[i] = q0 + np.floor((4096 - q0) / 32.0)
        else:
            P[i] = q0 - np.floor(q0 / 32.0)
    return c

@nb.njit(cache=True)
def enc_int(P, N, ctx, v, counts):
    # layout zero[8], sign[1], cls[8][30], mant[31][3]
    if v == 0:
        return code(P, N, ctx, 0, counts)
    cost = code(P, N, ctx, 1, counts)
    cost += code(P, N, 8, 1 if v < 0 else 0, counts)
    m = -v if v < 0 else v
    cls = 0
    t = m
    while t > 1:
        t >>= 1
        cls += 1
    for i in range(30):
        cost += code(P, N, 9 + ctx * 30 + i, 1 if cls > i else 0, counts)
        if cls == i:
            break
    node = 1
    i = cls - 1
    while i >= 0 and i >= cls - 2:
        bit = (m >> i) & 1
        cost += code(P, N, 9 + 240 + cls * 3 + node - 1, bit, counts)
        node = 2 * node + bit
        i -= 1
    if cls > 2:
        cost += cls - 2
    return cost

@nb.njit(cache=True)
def pred(s, t, order):
    if order == 0 or t == 0:
        return 0
    if order == 1 or t == 1:
        return s[t - 1]
    if order == 2 or t == 2:
        return 2 * s[t - 1] - s[t - 2]
    return 3 * s[t - 1] - 3 * s[t - 2] + s[t - 3]

@nb.njit(cache=True)
def seq_cost(s, order, counts, ctxmode):
    P = np.full(9 + 240 + 93, 2048.0)
    N = np.zeros(9 + 240 + 93)
    ctx = 1
    tot = 0.0
    prev = 0
    for t in range(s.shape[0]):
        r = s[t] - pred(s, t, order)
        tot += enc_int(P, N, ctx, r, counts)
        a = abs(r)
        if ctxmode == 0:
            ctx = 0 if r == 0 else (1 if a <= 2 else 2)
        else:
            # two previous residual magnitudes
            m = a + prev
            ctx = 0 if m == 0 else (1 if m <= 2 else (2 if m <= 6 else (3 if m <= 16 else 4)))
        prev = a
    return tot

def sequences(rec):
    seqs = []
    cur = None
    for g, kind, col, idx, r, s, n, mx in rec[rec[:, 1] == 1]:
        if idx == 0:
            if cur is not None:
                seqs.append(cur)
            cur = [col, []]
        cur[1].append(r)
    seqs.append(cur)
    out = []
    for order, rs in seqs:
        v = np.zeros(len(rs), np.int64)
        for t, r in enumerate(rs):
            p = 0 if order == 0 or t == 0 else (v[t-1] if order == 1 or t == 1 else 2*v[t-1]-v[t-2])
            v[t] = p + r
        out.append((order, v))
    return out

def main():
    for path in sys.argv[1:]:
        rec = np.fromfile(path, dtype=np.int32).reshape(-1, 8)
        seqs = sequences(rec)
        print(path, len(seqs), "sequences")
        base = sum(seq_cost(v, o, False, 0) for o, v in seqs) / 8
        print(f"  current            {base:9.0f} B")
        for name, f in [("counts", lambda o, v: seq_cost(v, o, True, 0)),
                        ("best order per seq", lambda o, v: min(seq_cost(v, oo, False, 0) for oo in range(3))),
                        ("best order 0-3 per seq", lambda o, v: min(seq_cost(v, oo, False, 0) for oo in range(4))),
                        ("best 0-3 counts ctx2", lambda o, v: min(seq_cost(v, oo, True, 1) for oo in range(4))),
                        ("ctx2", lambda o, v: seq_cost(v, o, False, 1)),
                        ]:
            c = sum(f(o, v) for o, v in seqs) / 8
            print(f"  {name:18s} {c:9.0f} B ({100*(c/base-1):+.1f} %)")
        # magnitude stats
        orders = np.bincount([o for o, v in seqs], minlength=3)
        print("  orders used", orders)

if __name__ == "__main__":
    main()
