"""Codec 3 positions integers: the current model against variants, on decoder dumps.
Coefficients: counts (count-based adaptation, 1/(n+1.5) floored at 1/64), carry (one
model per group for all columns, counts capped at CAP at each new column).
Sequences (mean axes, basis columns): order chosen by true cost among 0..2 or 0..3, per
column (as the header records) or per axis; counts; carry (one model for the group)."""
import sys, numpy as np, numba as nb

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

SIZE = 3 + 1 + 90 + 93

@nb.njit(cache=True)
def enc_int(P, N, ctx, v, counts):
    if v == 0:
        return code(P, N, ctx, 0, counts)
    cost = code(P, N, ctx, 1, counts)
    cost += code(P, N, 3, 1 if v < 0 else 0, counts)
    m = -v if v < 0 else v
    cls = 0
    t = m
    while t > 1:
        t >>= 1
        cls += 1
    for i in range(30):
        cost += code(P, N, 4 + ctx * 30 + i, 1 if cls > i else 0, counts)
        if cls == i:
            break
    node = 1
    i = cls - 1
    while i >= 0 and i >= cls - 2:
        bit = (m >> i) & 1
        cost += code(P, N, 94 + cls * 3 + node - 1, bit, counts)
        node = 2 * node + bit
        i -= 1
    if cls > 2:
        cost += cls - 2
    return cost

@nb.njit(cache=True)
def coef_cost(r, s, n, newcol, counts, carry, cap):
    P = np.full(SIZE, 2048.0)
    N = np.zeros(SIZE)
    tot = 0.0
    for x in range(r.shape[0]):
        if newcol[x]:
            if carry and x > 0 and newcol[x] == 1:
                for q in range(SIZE):
                    N[q] = min(N[q], cap)
            else:
                P[:] = 2048.0
                N[:] = 0
        if n[x] == 0:
            ctx = 1
        elif s[x] == 0:
            ctx = 0
        elif s[x] <= n[x]:
            ctx = 1
        else:
            ctx = 2
        tot += enc_int(P, N, ctx, r[x], counts)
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
def seq_cost(s, order, counts, P, N):
    ctx = 1
    tot = 0.0
    for t in range(s.shape[0]):
        r = s[t] - pred(s, t, order)
        tot += enc_int(P, N, ctx, r, counts)
        ctx = 0 if r == 0 else (1 if abs(r) <= 2 else 2)
    return tot

def fresh():
    return np.full(SIZE, 2048.0), np.zeros(SIZE)

def seq_total(groups, maxorder, per_axis, counts, carry, recorded):
    tot = 0.0
    for mean, cols in groups:
        units = [(None, mean)] + [(o, c) for o, c in cols]
        Pg, Ng = fresh()
        for ui, (rec_o, u) in enumerate(units):
            def run(o, a, P=None, N=None):
                if P is None:
                    P, N = fresh()
                return seq_cost(u[a], o, counts, P, N)
            if ui == 0:  # the mean: order per axis already in the format
                for a in range(3):
                    best = None
                    for o in range(maxorder + 1):
                        P, N = (Pg.copy(), Ng.copy()) if carry else fresh()
                        c = seq_cost(u[a], o, counts, P, N)
                        if best is None or c < best[0]:
                            best = (c, P, N)
                    tot += best[0]
                    if carry:
                        Pg, Ng = best[1], best[2]
                continue
            if recorded:
                orders = [[rec_o]]
            elif per_axis:
                orders = None
            else:
                orders = [[o] for o in range(maxorder + 1)]
            if per_axis and not recorded:
                for a in range(3):
                    best = None
                    for o in range(maxorder + 1):
                        P, N = (Pg.copy(), Ng.copy()) if carry else fresh()
                        c = seq_cost(u[a], o, counts, P, N)
                        if best is None or c < best[0]:
                            best = (c, P, N)
                    tot += best[0]
                    if carry:
                        Pg, Ng = best[1], best[2]
            else:
                best = None
                for (o,) in orders:
                    P, N = (Pg.copy(), Ng.copy()) if carry else fresh()
                    c = 0.0
                    for a in range(3):
                        if not carry:
                            P, N = fresh()
                        c += seq_cost(u[a], o, counts, P, N)
                    if best is None or c < best[0]:
                        best = (c, P, N)
                tot += best[0]
                if carry:
                    Pg, Ng = best[1], best[2]
    return tot

def load(path):
    rec = np.fromfile(path, dtype=np.int32).reshape(-1, 8)
    hdr = rec[rec[:, 1] == 9]
    seq = rec[rec[:, 1] == 1]
    coef = rec[rec[:, 1] == 2]
    # sequences back to values
    vals = []
    cur = None
    for g, kind, o, t, r, *_ in seq:
        if t == 0:
            cur = [o, []]
            vals.append(cur)
        cur[1].append(r)
    series = []
    for o, rs in vals:
        v = np.zeros(len(rs), np.int64)
        for t, r in enumerate(rs):
            p = 0 if o == 0 or t == 0 else (v[t-1] if o == 1 or t == 1 else 2*v[t-1]-v[t-2])
            v[t] = p + r
        series.append((o, v))
    groups = []
    pos = 0
    for g, kind, k, nv, sb, tau, _, _ in hdr:
        mean = [series[pos + a][1] for a in range(3)]
        pos += 3
        cols = []
        for j in range(k):
            cols.append((series[pos][0], [series[pos + a][1] for a in range(3)]))
            pos += 3
        groups.append((mean, cols))
    # coefficients: new column flags: 2 = new group, 1 = new column in the group
    newcol = np.zeros(len(coef), np.int64)
    gcol = coef[:, 0] * 100000 + coef[:, 2]
    newcol[1:] = (gcol[1:] != gcol[:-1]).astype(np.int64)
    newcol[0] = 2
    newcol[1:][(coef[1:, 0] != coef[:-1, 0])] = 2
    return hdr[:, 4].sum(), groups, coef[:, 4].astype(np.int64), coef[:, 5].astype(np.int64), coef[:, 6].astype(np.int64), newcol

def main():
    rows = []
    for path in sys.argv[1:]:
        stream, groups, r, s, n, newcol = load(path)
        c0 = coef_cost(r, s, n, newcol, False, False, 0) / 8
        q0 = seq_total(groups, 2, False, False, False, True) / 8
        out = {"set": path.replace(".dump", ""), "stream": stream, "current": c0 + q0}
        out["coef counts"] = coef_cost(r, s, n, newcol, True, False, 0) / 8 + q0
        out["coef carry"] = coef_cost(r, s, n, newcol, False, True, 0) / 8 + q0
        out["coef counts+carry16"] = coef_cost(r, s, n, newcol, True, True, 16) / 8 + q0
        out["coef counts+carry64"] = coef_cost(r, s, n, newcol, True, True, 64) / 8 + q0
        cbest = coef_cost(r, s, n, newcol, True, True, 16) / 8
        out["+seq true order 0-2"] = cbest + seq_total(groups, 2, False, False, False, False) / 8
        out["+seq order 0-3"] = cbest + seq_total(groups, 3, False, False, False, False) / 8
        out["+seq order 0-3 per axis"] = cbest + seq_total(groups, 3, True, False, False, False) / 8
        out["+seq 0-3 counts"] = cbest + seq_total(groups, 3, False, True, False, False) / 8
        out["+seq 0-3 counts carry"] = cbest + seq_total(groups, 3, False, True, True, False) / 8
        out["+seq 0-3 per axis counts carry"] = cbest + seq_total(groups, 3, True, True, True, False) / 8
        rows.append(out)
    keys = [k for k in rows[0] if k not in ("set", "stream")]
    print("| variant | " + " | ".join(r["set"] for r in rows) + " |")
    print("|---|" + "---:|" * len(rows))
    print("| stream bytes (real) | " + " | ".join(str(r["stream"]) for r in rows) + " |")
    for k in keys:
        if k == "current":
            print("| current model (B) | " + " | ".join(f"{r[k]:.0f}" for r in rows) + " |")
        else:
            print(f"| {k} | " + " | ".join(f"{100*(r[k]/r['current']-1):+.1f} %" for r in rows) + " |")

if __name__ == "__main__":
    main()
