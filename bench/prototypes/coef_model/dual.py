"""Two-rate probabilities: each context holds a count-adapted fast estimate (rate
max(1/(n+1.5), 1/F)) and slow estimate (max(1/(n+1.5), 1/S)); a bit is coded with their
mean.  Applied to the best design so far: coefficients counts+carry16 with 5 levels,
sequences order 0-3 per column, counts, carry, 4 levels of the previous two residuals."""
import sys, numpy as np, numba as nb
from combined import load, coef_cost
import combined

@nb.njit(cache=True)
def code(P, Q, N, i, bit, F, S):
    p = 0.5 * (P[i] + Q[i]) if S > 0 else P[i]
    p = min(max(p, 31.0), 4065.0)
    c = -np.log2((p if bit == 0 else 4096 - p) / 4096.0)
    n = N[i]
    target = 4096.0 if bit == 0 else 0.0
    rf = max(1.0 / (n + 1.5), 1.0 / F)
    P[i] = P[i] + (target - P[i]) * rf
    if S > 0:
        rs = max(1.0 / (n + 1.5), 1.0 / S)
        Q[i] = Q[i] + (target - Q[i]) * rs
    N[i] = n + 1
    return c

@nb.njit(cache=True)
def enc_int(P, Q, N, ctx, v, F, S):
    if v == 0:
        return code(P, Q, N, ctx, 0, F, S)
    cost = code(P, Q, N, ctx, 1, F, S)
    cost += code(P, Q, N, 16, 1 if v < 0 else 0, F, S)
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

SIZE = 17 + 16 * 30 + 93

@nb.njit(cache=True)
def coef(r, s, n, newcol, cap, F, S):
    P = np.full(SIZE, 2048.0); Q = np.full(SIZE, 2048.0); N = np.zeros(SIZE)
    tot = 0.0
    for x in range(r.shape[0]):
        if newcol[x]:
            if newcol[x] == 1:
                for q in range(SIZE):
                    N[q] = min(N[q], cap)
            else:
                P[:] = 2048.0; Q[:] = 2048.0; N[:] = 0
        if n[x] == 0:
            a = 1
        elif s[x] == 0:
            a = 0
        else:
            m4 = (4 * s[x]) // n[x]
            a = 1 if m4 <= 2 else (2 if m4 <= 4 else (3 if m4 <= 10 else 4))
        tot += enc_int(P, Q, N, a, r[x], F, S)
    return tot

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
def col_cost(u, o, P, Q, N, F, S):
    tot = 0.0
    for a in range(3):
        ctx = 1
        p1 = 0
        for t in range(u.shape[1]):
            r = u[a, t] - pred(u[a], t, o)
            tot += enc_int(P, Q, N, ctx, r, F, S)
            m = abs(r) + p1
            ctx = 0 if m == 0 else (1 if m <= 2 else (2 if m <= 6 else 3))
            p1 = abs(r)
    return tot

def seqs(groups, F, S, cap):
    tot = 0.0
    for mean, cols in groups:
        P = np.full(SIZE, 2048.0); Q = np.full(SIZE, 2048.0); N = np.zeros(SIZE)
        for u in [np.array(mean)] + [np.array(c) for o, c in cols]:
            best = None
            for o in range(4):
                P2, Q2, N2 = P.copy(), Q.copy(), np.minimum(N, cap)
                c = col_cost(u, o, P2, Q2, N2, F, S)
                if best is None or c < best[0]:
                    best = (c, P2, Q2, N2)
            tot += best[0]
            P, Q, N = best[1], best[2], best[3]
    return tot

if __name__ == "__main__":
    configs = [(64, 0, 16), (64, 0, 1e9), (32, 0, 1e9), (16, 128, 1e9), (16, 256, 1e9), (32, 256, 1e9), (16, 128, 16)]
    print("| set | current B | " + " | ".join(f"F{F} S{S} cap{cap:g}" for F, S, cap in configs) + " |")
    print("|---|---:|" + "---:|" * len(configs))
    for path in sys.argv[1:]:
        stream, groups, r, s, n, newcol = load(path)
        c0 = coef_cost(r, s, n, newcol, False, False, 0) / 8 + combined.seq_total(groups, 2, False, False, False, True) / 8
        vals = [(coef(r, s, n, newcol, min(cap, 1e9), F, S) + seqs(groups, F, S, cap)) / 8 for F, S, cap in configs]
        print(f"| {path[:-5]} | {c0:.0f} | " + " | ".join(f"{100*(v/c0-1):+.2f} %" for v in vals) + " |")
