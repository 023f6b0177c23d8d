"""Prototype: code lengths of codec 3's coefficient/basis integers under model variants.
Reads the decoder's dump (wt-proto): records int32[8] = g, kind, col, idx, r, s, n, mx*16+pred.
kind 9 = group header (col=k, idx=nv, r=stream bytes, s=tau); 1 = temporal sequence value
(col=order, s=ctx); 2 = coefficient (col=j, idx=traversal position, s=sum|r| of coded
neighbours, n=their count, mx = max |r|)."""
import sys, numpy as np, numba as nb

@nb.njit(cache=True)
def bitcost(p, bit):  # p = P(0) in 12 bits
    q = p if bit == 0 else 4096 - p
    return -np.log2(q / 4096.0)

@nb.njit(cache=True)
def upd_shift(P, i, bit):
    q = P[i]
    if bit == 0:
        P[i] = q + ((4096 - q) >> 5)
    else:
        P[i] = q - (q >> 5)

@nb.njit(cache=True)
def code(P, N, i, bit, counts, lim):
    # returns cost, updates
    c = bitcost(P[i], bit)
    if counts:
        n = N[i]
        # rate 1/(n+1.5) floored at 1/lim, in 16-bit fixed point approximated with float here
        rate = 1.0 / (n + 1.5)
        if rate < 1.0 / lim:
            rate = 1.0 / lim
        target = 4096.0 if bit == 0 else 0.0
        q = P[i] + (target - P[i]) * rate
        q = min(max(q, 31.0), 4065.0)
        P[i] = q
        N[i] = n + 1
    else:
        q = P[i]
        if bit == 0:
            P[i] = q + np.floor((4096 - q) / 32.0)
        else:
            P[i] = q - np.floor(q / 32.0)
    return c

# context layout for one model with NC contexts:
# zero[NC], sign[NS], cls[NC][30], mant[31][3]
@nb.njit(cache=True)
def enc_int(P, N, base_zero, base_sign, base_cls, base_mant, ctx, sctx, v, counts, lim):
    cost = 0.0
    if v == 0:
        return code(P, N, base_zero + ctx, 0, counts, lim)
    cost += code(P, N, base_zero + ctx, 1, counts, lim)
    cost += code(P, N, base_sign + sctx, 1 if v < 0 else 0, counts, lim)
    m = -v if v < 0 else v
    cls = 0
    t = m
    while t > 1:
        t >>= 1
        cls += 1
    for i in range(30):
        cost += code(P, N, base_cls + ctx * 30 + i, 1 if cls > i else 0, counts, lim)
        if cls == i:
            break
    node = 1
    i = cls - 1
    while i >= 0 and i >= cls - 2:
        bit = (m >> i) & 1
        cost += code(P, N, base_mant + cls * 3 + node - 1, bit, counts, lim)
        node = 2 * node + bit
        i -= 1
    if cls > 2:
        cost += cls - 2
    return cost

@nb.njit(cache=True)
def run(rec, variant, counts, lim, carry):
    """variant 0: current contexts (3 from neighbours); 1: 3 nb x 3 prev-column;
    2: 6 nb levels x 3 prev-col; 3: like 2 + sign ctx from prev column sign."""
    NCMAX = 64
    size = NCMAX + 4 + NCMAX * 30 + 31 * 3
    P = np.full(size, 2048.0)
    N = np.zeros(size)
    bz, bs, bc, bm = 0, NCMAX, NCMAX + 4, NCMAX + 4 + NCMAX * 30
    total_coef = 0.0
    total_seq = 0.0
    prevcol = np.zeros(200000, np.int64)
    curcol = np.zeros(200000, np.int64)
    lastj = -1
    seqctx_P = np.full(size, 2048.0)
    seqctx_N = np.zeros(size)
    lastseq = -1
    nrec = rec.shape[0]
    seqcount = 0
    for k in range(nrec):
        g, kind, col, idx, r, s, n, mx = rec[k]
        if kind == 9:
            lastj = -1
            seqcount = 0
            continue
        if kind == 1:
            if idx == 0:
                for q in range(size):
                    seqctx_P[q] = 2048.0
                    seqctx_N[q] = 0
            total_seq += enc_int(seqctx_P, seqctx_N, bz, bs, bc, bm, s, 0, r, counts, lim)
            continue
        j = col
        if j != lastj:
            # new column: swap, reset model (or carry)
            if lastj >= 0:
                for q in range(200000):
                    prevcol[q] = curcol[q]
            else:
                for q in range(200000):
                    prevcol[q] = -1
            if not carry or lastj < 0:
                for q in range(size):
                    P[q] = 2048.0
                    N[q] = 0
            else:
                for q in range(size):
                    if N[q] > 16:
                        N[q] = 16
            lastj = j
        pc = prevcol[idx]
        apc = -1 if pc < 0 else (pc if pc >= 0 else -pc)
        # neighbour context
        if variant == 0:
            if n == 0:
                ctx = 1
            elif s == 0:
                ctx = 0
            elif s <= n:
                ctx = 1
            else:
                ctx = 2
            sctx = 0
        else:
            if n == 0:
                a = 1 if variant == 1 else 2
            elif variant == 1:
                a = 0 if s == 0 else (1 if s <= n else 2)
            else:
                # mean |r| * 4 levels
                m4 = (4 * s) // n
                if s == 0: a = 0
                elif m4 <= 2: a = 1
                elif m4 <= 4: a = 2
                elif m4 <= 8: a = 3
                elif m4 <= 16: a = 4
                else: a = 5
            na = 3 if variant == 1 else 6
            if apc < 0:
                b = 3
            elif apc == 0:
                b = 0
            elif apc <= 2:
                b = 1
            else:
                b = 2
            ctx = a * 4 + b
            sctx = 0
            if variant == 3 and pc != 0 and pc != -1:
                sctx = 1 if pc > 0 else 2
        c = enc_int(P, N, bz, bs, bc, bm, ctx, sctx, r, counts, lim)
        total_coef += c
        curcol[idx] = r
    return total_coef, total_seq

def main():
    for path in sys.argv[1:]:
        rec = np.fromfile(path, dtype=np.int32).reshape(-1, 8)
        hdr = rec[rec[:, 1] == 9]
        stream_bytes = hdr[:, 4].sum()
        base = None
        print(f"{path}: groups {len(hdr)}, streams {stream_bytes} B, coef ints {np.sum(rec[:,1]==2)}, seq ints {np.sum(rec[:,1]==1)}")
        for name, v, counts, lim, carry in [("current", 0, False, 64, False),
                                            ("counts", 0, True, 64, False),
                                            ("carry", 0, False, 64, True),
                                            ("counts+carry", 0, True, 64, True),
                                            ("ctx nbxprev", 1, False, 64, False),
                                            ("ctx nbxprev counts", 1, True, 64, False),
                                            ("ctx6xprev counts", 2, True, 64, False),
                                            ("ctx6xprev counts carry", 2, True, 64, True),
                                            ("ctx6xprev+sign counts carry", 3, True, 64, True),
                                            ("ctx6xprev counts lim128 carry", 2, True, 128, True)]:
            c, s = run(rec, v, counts, lim, carry)
            tot = (c + s) / 8
            if base is None:
                base = tot
            print(f"  {name:32s} coef {c/8:9.0f} B  seq {s/8:8.0f} B  total {tot:9.0f} B  ({100*(tot/base-1):+.1f} %)")

main()
