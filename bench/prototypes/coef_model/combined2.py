"""Follow-up of combined.py: the sequences' contexts with counts+carry (order 0-3 per
column): the current (previous residual, 3 levels) against adding the previous axis's
residual at the same frame (x -> y -> z), and 5 levels of the previous two residuals."""
import sys, numpy as np, numba as nb
from combined import code, enc_int, pred, load, coef_cost, fresh
import combined

SIZE2 = 16 + 1 + 16 * 30 + 93

@nb.njit(cache=True)
def enc_int2(P, N, ctx, v, counts):
    if v == 0:
        return code(P, N, ctx, 0, counts)
    cost = code(P, N, ctx, 1, counts)
    cost += code(P, N, 16, 1 if v < 0 else 0, counts)
    m = -v if v < 0 else v
    cls = 0
    t = m
    while t > 1:
        t >>= 1
        cls += 1
    for i in range(30):
        cost += code(P, N, 17 + ctx * 30 + i, 1 if cls > i else 0, counts)
        if cls == i:
            break
    node = 1
    i = cls - 1
    while i >= 0 and i >= cls - 2:
        bit = (m >> i) & 1
        cost += code(P, N, 17 + 480 + cls * 3 + node - 1, bit, counts)
        node = 2 * node + bit
        i -= 1
    if cls > 2:
        cost += cls - 2
    return cost

@nb.njit(cache=True)
def lvl(a):
    return 0 if a == 0 else (1 if a <= 2 else 2)

@nb.njit(cache=True)
def col_cost(u, o, mode, P, N):
    """u: 3 x tau; mode 0: ctx prev residual; 1: x prev axis residual at t; 2: 5 levels of two previous."""
    tot = 0.0
    tau = u.shape[1]
    prevaxis = np.zeros(tau, np.int64)
    for a in range(3):
        ctx = 1
        p1 = 0
        cur = np.zeros(tau, np.int64)
        for t in range(tau):
            r = u[a, t] - pred(u[a], t, o)
            if mode == 1:
                c = ctx * 4 + (3 if a == 0 else lvl(abs(prevaxis[t])))
            else:
                c = ctx
            tot += enc_int2(P, N, c, r, True)
            if mode == 2:
                m = abs(r) + p1
                ctx = 0 if m == 0 else (1 if m <= 2 else (2 if m <= 6 else 3))
            else:
                ctx = lvl(abs(r))
            p1 = abs(r)
            cur[t] = r
        prevaxis = cur
    return tot

def seqs(groups, mode, maxo=3):
    tot = 0.0
    for mean, cols in groups:
        P = np.full(SIZE2, 2048.0); N = np.zeros(SIZE2)
        units = [np.array(mean)] + [np.array(c) for o, c in cols]
        for u in units:
            best = None
            for o in range(maxo + 1):
                P2, N2 = P.copy(), N.copy()
                c = col_cost(u, o, mode, P2, N2)
                if best is None or c < best[0]:
                    best = (c, P2, N2)
            tot += best[0]
            P, N = best[1], best[2]
    return tot

if __name__ == "__main__":
    rows = []
    for path in sys.argv[1:]:
        stream, groups, r, s, n, newcol = load(path)
        c0 = coef_cost(r, s, n, newcol, False, False, 0) / 8
        q0 = combined.seq_total(groups, 2, False, False, False, True) / 8
        cb = coef_cost(r, s, n, newcol, True, True, 16) / 8
        row = [path.replace('.dump', ''), c0 + q0]
        for mode in (0, 1, 2):
            row.append(cb + seqs(groups, mode) / 8)
        rows.append(row)
    print("| set | current B | seq ctx as now | + previous axis | 4 levels of two |")
    print("|---|---:|---:|---:|---:|")
    for r0 in rows:
        print(f"| {r0[0]} | {r0[1]:.0f} | " + " | ".join(f"{100*(x/r0[1]-1):+.1f} %" for x in r0[2:]) + " |")
