"""Sign contexts on top of dual.py's best design (F16 S128): sequences' sign by the
previous residual's sign (0, +, -), coefficients' sign by the sign of the sum of the
earlier neighbours' residuals (needs their signed sum: not in the dump, so only the
sequences are tried)."""
import sys, numpy as np, numba as nb
from combined import load, coef_cost
import combined
from dual import code, pred, SIZE, coef

@nb.njit(cache=True)
def enc_int_s(P, Q, N, ctx, sctx, v, F, S):
    if v == 0:
        return code(P, Q, N, ctx, 0, F, S)
    cost = code(P, Q, N, ctx, 1, F, S)
    cost += code(P, Q, N, 13 + sctx, 1 if v < 0 else 0, F, S)
    m = -v if v < 0 else v
    cls = 0
    t = m
    while t > 1:
        t >>= 1
        cls += 1
    for i in range(30):
        cost += code(P, Q, N, 17 + ctx * 30 + i, 1 if cls > i else 0, F, S)
        if cls == i:
            break
    node = 1
    i = cls - 1
    while i >= 0 and i >= cls - 2:
        bit = (m >> i) & 1
        cost += code(P, Q, N, 17 + 480 + cls * 3 + node - 1, bit, F, S)
        node = 2 * node + bit
        i -= 1
    if cls > 2:
        cost += cls - 2
    return cost

@nb.njit(cache=True)
def col_cost(u, o, P, Q, N, F, S, signmode):
    tot = 0.0
    for a in range(3):
        ctx = 1
        p1 = 0
        prev = 0
        for t in range(u.shape[1]):
            r = u[a, t] - pred(u[a], t, o)
            sctx = 0
            if signmode == 1:
                sctx = 0 if prev == 0 else (1 if prev > 0 else 2)
            tot += enc_int_s(P, Q, N, ctx, sctx, r, F, S)
            m = abs(r) + p1
            ctx = 0 if m == 0 else (1 if m <= 2 else (2 if m <= 6 else 3))
            p1 = abs(r)
            prev = r
    return tot

def seqs(groups, signmode):
    tot = 0.0
    for mean, cols in groups:
        P = np.full(SIZE, 2048.0); Q = np.full(SIZE, 2048.0); N = np.zeros(SIZE)
        for u in [np.array(mean)] + [np.array(c) for o, c in cols]:
            best = None
            for o in range(4):
                P2, Q2, N2 = P.copy(), Q.copy(), N.copy()
                c = col_cost(u, o, P2, Q2, N2, 16, 128, signmode)
                if best is None or c < best[0]:
                    best = (c, P2, Q2, N2)
            tot += best[0]
            P, Q, N = best[1], best[2], best[3]
    return tot

if __name__ == "__main__":
    for path in sys.argv[1:]:
        stream, groups, r, s, n, newcol = load(path)
        a, b = seqs(groups, 0) / 8, seqs(groups, 1) / 8
        print(f"{path[:-5]}: sequences {a:.0f} B, with the sign context {b:.0f} B ({100*(b/a-1):+.2f} %, {b-a:+.0f} B)")
