"""Coefficient contexts with counts+carry (cap 16): as now (3 levels of the coded
neighbours' residuals), 5 levels, 5 levels x the previous column's residual at the
same vertex (3 levels), 3 x 3."""
import sys, numpy as np, numba as nb
from combined import load, coef_cost
from combined2 import enc_int2

@nb.njit(cache=True)
def coef2(r, s, n, newcol, mode, cap):
    size = 17 + 16 * 30 + 93
    P = np.full(size, 2048.0)
    N = np.zeros(size)
    tot = 0.0
    prev = np.zeros(r.shape[0], np.int64)
    colstart = 0
    prevstart = -1
    for x in range(r.shape[0]):
        if newcol[x]:
            if newcol[x] == 1:
                for q in range(size):
                    N[q] = min(N[q], cap)
                prevstart = colstart
            else:
                P[:] = 2048.0
                N[:] = 0
                prevstart = -1
            colstart = x
        i = x - colstart
        if n[x] == 0:
            a = 1
        elif s[x] == 0:
            a = 0
        elif mode == 0 or mode == 3:
            a = 1 if s[x] <= n[x] else 2
        else:
            m4 = (4 * s[x]) // n[x]
            a = 1 if m4 <= 2 else (2 if m4 <= 4 else (3 if m4 <= 10 else 4))
        if mode >= 2:
            pc = abs(r[prevstart + i]) if prevstart >= 0 and prevstart + i < colstart else -1
            b = 2 if pc < 0 else (0 if pc == 0 else 1)
            ctx = a * 3 + b
        else:
            ctx = a
        tot += enc_int2(P, N, ctx, r[x], True)
    return tot

if __name__ == "__main__":
    print("| set | current coef B | counts+carry | 5 levels | 5 x prev column | 3 x prev column |")
    print("|---|---:|---:|---:|---:|---:|")
    for path in sys.argv[1:]:
        stream, groups, r, s, n, newcol = load(path)
        c0 = coef_cost(r, s, n, newcol, False, False, 0) / 8
        vals = [coef2(r, s, n, newcol, m, 16) / 8 for m in (0, 1, 2, 3)]
        print(f"| {path[:-5]} | {c0:.0f} | " + " | ".join(f"{100*(v/c0-1):+.1f} %" for v in vals) + " |")
