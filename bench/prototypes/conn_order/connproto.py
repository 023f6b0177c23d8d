#!/usr/bin/env python3
"""Estimate an order-keeping CONN description built as
   encoding 3's traversal + the permutations back to the input orders.

For each mesh: the traversal (FIFO gate walk of stm__conn_trav_order, as in
scripts/conn_traversal_proto.py, but returning the input cell index and rotation of each
placed triangle), its encoding-3 cost (the prototype's cost model, run on the reordered
mesh), then adaptive-model costs (12-bit contexts moving 1/32, and an emulation of
stm__int_model) of several ways of describing the vertex permutation, the cell
permutation and the rotations.  Nothing is written: bits = sum of -log2 P as the model
stood.  Usage: connproto.py NAME [...]  (reads ../shared/data/NAME/NAME.obj beside the repository, or $STM_SHARED_DATA/NAME/NAME.obj; writes $CONN_OUT/results.json, /tmp by default)
"""
import json
import math
import os
import sys
from collections import deque

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.join(HERE, "..", "..", "..")
sys.path.insert(0, os.path.join(REPO, "scripts"))
import conn_traversal_proto as proto  # noqa: E402  (read only; its cost model)

DATA = os.path.join(os.environ.get("STM_SHARED_DATA", os.path.join(REPO, "..", "shared", "data")), "%s", "%s.obj")


# ---------------------------------------------------------------- models
class Bin:
    """Adaptive binary contexts as range_coder.h: 12-bit P(0), init 2048, shift 5."""

    def __init__(self):
        self.p = {}
        self.bits = 0.0

    def bit(self, name, b):
        p = self.p.get(name, 2048)
        q = p / 4096.0 if not b else 1 - p / 4096.0
        self.bits += -math.log2(q)
        if b:
            p -= p >> 5
        else:
            p += (4096 - p) >> 5
        self.p[name] = p

    def cost(self, name, b):
        p = self.p.get(name, 2048)
        q = p / 4096.0 if not b else 1 - p / 4096.0
        return -math.log2(q)

    def unary(self, name, k, n):
        """truncated unary of k in [0, n-1]"""
        for i in range(n - 1):
            self.bit((name, i), k > i)
            if k == i:
                break

    def int(self, name, ctx, v):
        """stm__int_model: zero[ctx], sign, unary class[ctx], 2 mantissa bits in
        context per class, the rest direct."""
        ctx = min(ctx, 2)
        if v == 0:
            self.bit((name, "z", ctx), 0)
            return
        self.bit((name, "z", ctx), 1)
        self.bit((name, "s"), v < 0)
        m = abs(v)
        cls = m.bit_length() - 1
        for i in range(30):
            self.bit((name, "c", ctx, i), cls > i)
            if cls == i:
                break
        node = 1
        for i in range(cls - 1, max(cls - 3, -1), -1):
            b = (m >> i) & 1
            self.bit((name, "m", cls, node), b)
            node = 2 * node + b
        if cls > 2:
            self.bits += cls - 2

    def int_cost(self, name, ctx, v):
        ctx = min(ctx, 2)
        if v == 0:
            return self.cost((name, "z", ctx), 0)
        c = self.cost((name, "z", ctx), 1) + self.cost((name, "s"), v < 0)
        m = abs(v)
        cls = m.bit_length() - 1
        for i in range(30):
            c += self.cost((name, "c", ctx, i), cls > i)
            if cls == i:
                break
        node = 1
        for i in range(cls - 1, max(cls - 3, -1), -1):
            b = (m >> i) & 1
            c += self.cost((name, "m", cls, node), b)
            node = 2 * node + b
        return c + max(cls - 2, 0)


def wrap(d, n):
    """difference wrapped modulo n into [-h, n-1-h]"""
    h = (n - 1) // 2
    d %= n
    return d - n if d > n - 1 - h else d


def code_with_bases(cx, tag, x, succ, bases, n, ctx=0, kmax=8):
    """x: value in [0, n).  succ: predicted value (one bit), or None.
    bases: candidate predictors, most likely first; the encoder picks the cheapest
    (index truncated unary + wrapped difference)."""
    if succ is not None:
        cx.bit((tag, "succ", ctx), x != succ)
        if x == succ:
            return "succ"
    bl = []
    for b in bases:
        if b not in bl:
            bl.append(b)
            if len(bl) >= kmax:
                break
    if not bl:
        bl = [succ if succ is not None else 0]
    best, bi = None, 0
    for i, b in enumerate(bl):
        d = wrap(x - b, n)
        c = cx.int_cost((tag, "d"), ctx, d)
        for j in range(len(bl) - 1):
            c += cx.cost((tag, "k", ctx, j), i > j)
            if i == j:
                break
        if best is None or c < best:
            best, bi = c, i
    cx.unary((tag, "k", ctx), bi, len(bl))
    cx.int((tag, "d"), ctx, wrap(x - bl[bi], n))
    return "zero" if x == bl[bi] else "diff"


class Fenwick:
    """the set of unused values 0..n-1; rank(x) = number of unused values < x"""

    def __init__(self, n):
        self.n = n
        self.t = [0] * (n + 1)
        for i in range(n):
            self.add(i, 1)
        self.left = n

    def add(self, i, d):
        i += 1
        while i <= self.n:
            self.t[i] += d
            i += i & -i

    def rank(self, x):
        s = 0
        while x > 0:
            s += self.t[x]
            x -= x & -x
        return s

    def remove(self, x):
        self.add(x, -1)
        self.left -= 1

    def smallest(self):
        # smallest unused value (binary descent)
        pos, rem = 0, 1
        step = 1 << self.n.bit_length()
        while step:
            if pos + step <= self.n and self.t[pos + step] < rem:
                pos += step
                rem -= self.t[pos]
            step >>= 1
        return pos


def code_ranked(cx, tag, x, fw, bases, ctx=0, kmax=8, succ=True):
    """x unused in fw.  One bit: x == smallest unused (if succ).  Else the best base
    (index truncated unary) and the difference of ranks among the unused values,
    wrapped modulo the number of unused values (exclusion: the alphabet shrinks)."""
    n = fw.left
    if succ:
        s = fw.smallest()
        cx.bit((tag, "succ", ctx), x != s)
        if x == s:
            fw.remove(x)
            return "succ"
    bl = []
    for b in bases:
        if b not in bl:
            bl.append(b)
            if len(bl) >= kmax:
                break
    if not bl:
        bl = [0]
    rx = fw.rank(x)
    best, bi, bd = None, 0, 0
    for i, b in enumerate(bl):
        d = wrap(rx - fw.rank(b), n)
        c = cx.int_cost((tag, "d"), ctx, d)
        for j in range(len(bl) - 1):
            c += cx.cost((tag, "k", ctx, j), i > j)
            if i == j:
                break
        if best is None or c < best:
            best, bi, bd = c, i, d
    cx.unary((tag, "k", ctx), bi, len(bl))
    cx.int((tag, "d"), ctx, bd)
    fw.remove(x)
    return "zero" if bd == 0 else "diff"


# ---------------------------------------------------------------- mesh and traversal
def load(name):
    nv = 0
    tris = []
    for line in open(DATA % (name, name)):
        if line.startswith("v "):
            nv += 1
        elif line.startswith("f "):
            ids = [int(t.split("/")[0]) for t in line.split()[1:]]
            ids = [i - 1 if i > 0 else nv + i for i in ids]
            for k in range(1, len(ids) - 1):
                tris.append((ids[0], ids[k], ids[k + 1]))
    return np.array(tris, dtype=np.int64), nv


def traverse(tris):
    """stm__conn_trav_order for triangles (FIFO gates).  Returns order (input cell of
    each traversal position), rot (out[i] = in[(i + rot) % 3]), parent (traversal
    position of the gate's triangle, -1 for a seed)."""
    nt = len(tris)
    inc = {}
    for t, (x, y, z) in enumerate(tris):
        for v in {int(x), int(y), int(z)}:
            inc.setdefault(v, []).append(t)
    done = np.zeros(nt, bool)
    count = {}
    order, rot, parent = [], [], []
    gates = deque()
    seed = 0
    ek = lambda a, b: (a, b) if a < b else (b, a)  # noqa: E731

    def emit(t, r, par):
        x = [int(v) for v in tris[t]]
        p = (x[r % 3], x[(r + 1) % 3], x[(r + 2) % 3])
        order.append(t)
        rot.append(r)
        parent.append(par)
        for i in range(3):
            a, b = p[i], p[(i + 1) % 3]
            if a != b:
                count[ek(a, b)] = count.get(ek(a, b), 0) + 1
        return p

    while len(order) < nt:
        if not gates:
            while done[seed]:
                seed += 1
            done[seed] = True
            p = emit(seed, 0, -1)
            for i in range(3):
                if p[i] != p[(i + 1) % 3]:
                    gates.append((p[i], p[(i + 1) % 3], len(order) - 1))
            continue
        a, b, gp = gates.popleft()
        if count.get(ek(a, b), 0) >= 2:
            continue
        la, lb = inc[a], inc[b]
        lst = la if len(la) <= len(lb) else lb
        found = -1
        for t in lst[:256]:
            if not done[t] and a in tris[t] and b in tris[t]:
                found = t
                break
        if found < 0:
            continue
        done[found] = True
        x = [int(v) for v in tris[found]]
        r = None
        for rr in range(3):
            if x[rr] == b and x[(rr + 1) % 3] == a:
                r = rr
        if r is None:
            for rr in range(3):
                if x[rr] == a and x[(rr + 1) % 3] == b:
                    r = rr
        if r is None:
            r = 0
        p = emit(found, r, gp)
        w = p[2]
        for e in ((p[1], w), (w, p[0])):
            if e[0] != e[1]:
                gates.append((e[0], e[1], len(order) - 1))
    return order, rot, parent


# ---------------------------------------------------------------- analysis
def lg_fact(n):
    return math.lgamma(n + 1) / math.log(2)


SHUFFLE = False


def analyse(name):
    tris, V = load(name)
    if SHUFFLE:  # leak test: random vertex ids, cell order and rotations
        rng = np.random.default_rng(1)
        perm = rng.permutation(V)
        tris = perm[tris]
        tris = tris[rng.permutation(len(tris))]
        r = rng.integers(0, 3, len(tris))
        tris = np.stack([tris[np.arange(len(tris)), (r + k) % 3] for k in range(3)], 1)
    T = len(tris)
    out = {"mesh": name, "V": V, "T": T}
    order, rot, parent = traverse(tris)
    tpos = np.empty(T, np.int64)
    tpos[np.array(order)] = np.arange(T)
    # traversal triangles (input ids), vertex numbering by first appearance
    ttris = []
    for t, r in zip(order, rot):
        x = [int(v) for v in tris[t]]
        ttris.append((x[r], x[(r + 1) % 3], x[(r + 2) % 3]))
    new_of = {}
    vorder = []  # input id of each new id
    for p in ttris:
        for v in p:
            if v not in new_of:
                new_of[v] = len(vorder)
                vorder.append(v)
    used = set(vorder)
    for v in range(V):
        if v not in used:  # isolated: after the others, in input order (cost 0)
            new_of[v] = len(vorder)
            vorder.append(v)
    Vc = len(used)
    out["isolated"] = V - Vc
    # encoding 3 cost on the reordered mesh (the prototype's model, FIFO)
    rt = [tuple(new_of[v] for v in p) for p in ttris]
    e3bits, st = proto.cost(rt, False, V)
    out["enc3_proto"] = e3bits / T
    out["enc3_stats"] = st

    # mesh vertex adjacency (known to the decoder from the connectivity)
    adj = [[] for _ in range(V)]
    for p in ttris:  # in traversal order: earlier neighbours first
        for i in range(3):
            a, b = p[i], p[(i + 1) % 3]
            if a != b:
                if b not in adj[a]:
                    adj[a].append(b)
                if a not in adj[b]:
                    adj[b].append(a)
    # edge -> cells (input cell ids)
    edge_cells = {}
    for t, (x, y, z) in enumerate(tris):
        for a, b in ((x, y), (y, z), (z, x)):
            a, b = int(a), int(b)
            if a != b:
                edge_cells.setdefault((min(a, b), max(a, b)), []).append(t)
    # every list the decoder walks must be in an order it knows: traversal position,
    # never the input cell index (that is what is being coded)
    for cl in edge_cells.values():
        cl.sort(key=lambda d: tpos[d])
    cell_nb = [[] for _ in range(T)]
    for cl in edge_cells.values():
        for c in cl:
            for d in cl:
                if d != c and d not in cell_nb[c]:
                    cell_nb[c].append(d)
    vert_cells = [[] for _ in range(V)]
    for t, (x, y, z) in enumerate(tris):
        for v in {int(x), int(y), int(z)}:
            vert_cells[v].append(t)
    for cl in vert_cells:
        cl.sort(key=lambda d: tpos[d])

    def par_bases(v, coded):
        """parallelograms in id space: for a cell (v, p, q) with p, q known and the
        cell across (p, q) having a known third vertex o: p + q - o (mod V)."""
        out_ = []
        for t in vert_cells[v]:
            x = [int(u) for u in tris[t]]
            o2 = [u for u in x if u != v]
            if len(o2) != 2 or not (coded[o2[0]] and coded[o2[1]]):
                continue
            p, q = o2
            for d in edge_cells.get((min(p, q), max(p, q)), ()):
                if d == t:
                    continue
                o = [int(u) for u in tris[d] if u != p and u != q]
                if o and coded[o[0]] and o[0] != v:
                    out_.append((p + q - o[0]) % V)
        return out_

    # ---- input-order diagnostics
    fa = []
    seen = set()
    for p in tris:
        for v in p:
            v = int(v)
            if v not in seen:
                seen.add(v)
                fa.append(v)
    fa = np.array(fa)
    out["vert_is_first_appearance"] = float(np.mean(np.diff(fa) == 1)) if len(fa) > 1 else 1.0
    keys = {
        "min": tris.min(1),
        "first": tris[:, 0],
        "max": tris.max(1),
    }
    srt = np.sort(tris, 1)
    out["cells_sorted_frac"] = {k: float(np.mean(np.diff(v) >= 0)) for k, v in keys.items()}
    lex = np.lexsort((srt[:, 2], srt[:, 1], srt[:, 0]))
    out["cells_sorted_frac"]["lex"] = float(np.mean(np.diff(lex) == 1))
    out["first_corner_is_min"] = float(np.mean(tris[:, 0] == tris.min(1)))
    out["trav_rot0"] = float(np.mean(np.array(rot) == 0))

    res = {}

    # ================= vertex permutation, traversal order (new id -> input id)
    # V1: delta vs previous vertex's input id
    cx = Bin()
    for i in range(1, Vc):
        cx.int("v1", 0, wrap(vorder[i] - vorder[i - 1], V))
    res["V1_prev_delta"] = cx.bits
    # V2: succ (= max so far + 1) bit, then best base among prev vertex and placed
    # neighbours (most recently placed first), index + delta
    cx = Bin()
    mx = -1
    hist = {"succ": 0, "zero": 0, "diff": 0}
    for i in range(Vc):
        x = vorder[i]
        nbs = [u for u in adj[x] if new_of[u] < i]
        nbs.sort(key=lambda u: -new_of[u])
        bases = ([vorder[i - 1]] if i else []) + nbs
        k = code_with_bases(cx, "v2", x, (mx + 1) % V, bases, V, ctx=0)
        hist[k] += 1
        mx = max(mx, x)
    res["V2_trav_nb"] = cx.bits
    out["V2_hist"] = hist

    # ================= cell permutation, traversal order (position -> input cell)
    # C1: delta vs previous cell's input index
    cx = Bin()
    for i in range(1, T):
        cx.int("c1", 0, wrap(order[i] - order[i - 1], T))
    res["C1_prev_delta"] = cx.bits
    # C2: succ = (max input cell so far + 1), then bases: parent (gate) cell, previous
    # cell, placed edge neighbours
    cx = Bin()
    mx = -1
    hist = {"succ": 0, "zero": 0, "diff": 0}
    for i in range(T):
        c = order[i]
        bases = []
        if parent[i] >= 0:
            bases.append(order[parent[i]] + 1)
            bases.append(order[parent[i]] - 1)
        if i:
            bases.append(order[i - 1] + 1)
        nb = [d for d in cell_nb[c] if tpos[d] < i]
        nb.sort(key=lambda d: -tpos[d])
        bases += [d + 1 for d in nb]
        k = code_with_bases(cx, "c2", c, (mx + 1) % T, bases, T, ctx=0 if parent[i] >= 0 else 1)
        hist[k] += 1
        mx = max(mx, c)
    res["C2_trav_nb"] = cx.bits
    out["C2_hist"] = hist

    # C3: input order: which cell comes next, among cells known by adjacency.
    # candidates: unplaced edge-neighbours of the recently placed cells (MTF of the
    # last 8 placed), then unplaced vertex-neighbours of the last cell, then the first
    # unplaced cell in traversal order; else explicit: traversal position as a
    # difference from the previous cell's position (rank among unplaced would be
    # cheaper; not done).  key=True adds the unplaced cell with the smallest
    # (min input vertex id) first (needs the vertex ids decoded first).
    def c3(key):
        cx = Bin()
        placed = np.zeros(T, bool)
        recent = []
        nxt_t = 0
        hist = {"cand": 0, "expl": 0}
        idxs = []
        # for key: cells sorted by (min id, pos)
        if key:
            korder = list(np.lexsort((np.arange(T), tris.min(1))))
            kptr = 0
        for i in range(T):
            c = order_in[i]
            cand = []
            if key:
                while placed[korder[kptr]]:
                    kptr += 1
                cand.append(int(korder[kptr]))
            for r in recent:
                for d in cell_nb[r]:
                    if not placed[d] and d not in cand:
                        cand.append(d)
            if recent:
                last = recent[0]
                for v in set(int(v) for v in tris[last]):
                    for d in vert_cells[v]:
                        if not placed[d] and d not in cand:
                            cand.append(d)
            while nxt_t < T and placed[order[nxt_t]]:
                nxt_t += 1
            if nxt_t < T and order[nxt_t] not in cand:
                cand.append(order[nxt_t])
            cand = cand[:16]
            ctx = min(len(cand), 3)
            hit = c in cand
            cx.bit(("c3hit", ctx), not hit)
            if hit:
                k = cand.index(c)
                cx.unary(("c3k", ctx >= 2), k, len(cand))
                hist["cand"] += 1
                idxs.append(k)
            else:
                prevp = tpos[recent[0]] if recent else -1
                cx.int("c3d", 0, wrap(int(tpos[c]) - int(prevp) - 1, T))
                hist["expl"] += 1
            placed[c] = True
            if c in recent:
                recent.remove(c)
            recent.insert(0, c)
            del recent[8:]
        return cx.bits, hist, np.bincount(idxs, minlength=4)[:6].tolist() if idxs else []

    order_in = list(range(T))
    b, h, ki = c3(False)
    res["C3_input_adj"] = b
    out["C3_hist"] = h
    out["C3_idx_hist"] = ki
    b, h, ki = c3(True)
    res["C3k_input_adj_key"] = b
    out["C3k_hist"] = h

    # ================= vertex ids in the input cells' first-appearance order
    # (needs the cell order first).  succ = max so far + 1; bases: placed mesh
    # neighbours (most recently coded first), previous coded vertex.
    cx = Bin()
    coded = np.zeros(V, bool)
    last_coded = {}
    mx = -1
    prev = None
    hist = {"succ": 0, "zero": 0, "diff": 0}
    step = 0
    for t in range(T):
        for v in tris[t]:
            v = int(v)
            if coded[v]:
                continue
            nbs = [u for u in adj[v] if coded[u]]
            nbs.sort(key=lambda u: -last_coded[u])
            bases = ([prev] if prev is not None else []) + nbs
            k = code_with_bases(cx, "v3", v, (mx + 1) % V, bases, V)
            hist[k] += 1
            coded[v] = True
            last_coded[v] = step
            step += 1
            mx = max(mx, v)
            prev = v
    res["V3_input_fa"] = cx.bits
    out["V3_hist"] = hist

    # ================= ranked (exclusion) variants of the vertex codes
    # V2r: traversal order; bases prev vertex, placed neighbours; ranks among unused
    cx = Bin()
    fw = Fenwick(V)
    hist = {"succ": 0, "zero": 0, "diff": 0}
    mx = None
    for i in range(Vc):
        x = vorder[i]
        nbs = [u for u in adj[x] if new_of[u] < i]
        nbs.sort(key=lambda u: -new_of[u])
        bases = ([vorder[i - 1], mx] if i else []) + nbs
        hist[code_ranked(cx, "v2r", x, fw, bases)] += 1
        mx = x if mx is None else max(mx, x)
    res["V2r_trav_nb_ranked"] = cx.bits
    cx = Bin()
    fw = Fenwick(V)
    codedv = np.zeros(V, bool)
    mx = None
    for i in range(Vc):
        x = vorder[i]
        nbs = [u for u in adj[x] if new_of[u] < i]
        nbs.sort(key=lambda u: -new_of[u])
        bases = par_bases(x, codedv)[:2] + ([vorder[i - 1], mx] if i else []) + nbs
        code_ranked(cx, "v2p", x, fw, bases)
        codedv[x] = True
        mx = x if mx is None else max(mx, x)
    res["V2rp_trav_nb_ranked_par"] = cx.bits
    out["V2r_hist"] = hist

    def v3r(corner_order, par=False):
        cx = Bin()
        fw = Fenwick(V)
        coded = np.zeros(V, bool)
        last_coded = {}
        prev = None
        mx = None
        hist = {"succ": 0, "zero": 0, "diff": 0}
        step = 0
        for t in range(T):
            for v in corner_order(t):
                if coded[v]:
                    continue
                nbs = [u for u in adj[v] if coded[u]]
                nbs.sort(key=lambda u: -last_coded[u])
                bases = ([prev, mx] if prev is not None else []) + nbs
                if par:
                    bases = par_bases(v, coded)[:2] + bases
                hist[code_ranked(cx, "v3r", v, fw, bases)] += 1
                coded[v] = True
                last_coded[v] = step
                step += 1
                prev = v
                mx = v if mx is None else max(mx, v)
        return cx.bits, hist

    b, h = v3r(lambda t: [int(v) for v in tris[t]])
    res["V3r_input_fa_ranked"] = b
    out["V3r_hist"] = h
    # corners in the traversal's stored rotation (so rotation can be coded after ids)
    b, h = v3r(lambda t: list(ttris[tpos[t]]))
    res["V3rc_fa_canon_ranked"] = b
    b, h = v3r(lambda t: [int(v) for v in tris[t]], par=True)
    res["V3rp_input_fa_ranked_par"] = b
    out["V3rp_hist"] = h

    # ================= C8: C6 whose explicit branch (a cell not among the candidates)
    # first says whether the cell has a corner seen already (its id is known in scheme
    # D); if so the smallest such id is coded against the min ids of the 4 most recent
    # cells, then the index among the unplaced cells whose smallest seen corner it is.
    # C6: as C4, but each candidate in turn is a binary "this one?"
    # decision whose context is the candidate's type (which recent cell, which edge
    # or corner) and the previous cell's type (a strip / quad-pair pattern is learnt).
    # C4 (below the next line) for reference: candidates across the edges of the recent
    # cells (in their input rotation), rotation coded in the same pass (R4) from the
    # position of the shared edge; explicit cells ranked among unplaced traversal
    # positions.
    cx = Bin()
    cr8 = Bin()  # rotation bits kept apart
    r5y = Bin()  # rotation from which corners are new (in input order) / min id
    r6y = Bin()  # shared edge if attached across one, else as r5
    seen = np.zeros(V, bool)
    placed = np.zeros(T, bool)
    fwt = Fenwick(T)
    recent = []
    nxt_t = 0
    prevt = ("X",)
    hist = {"cand": 0, "expl": 0}
    kh = []
    for i in range(T):
        c = i
        cand, how, typ = [], [], []
        for j, r in enumerate(recent):
            x = tris[r]
            for e in range(3):
                u, v = int(x[e]), int(x[(e + 1) % 3])
                if u == v:
                    continue
                for d in edge_cells.get((min(u, v), max(u, v)), ()):
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        how.append((min(j, 1), e, u, v))
                        typ.append(("E", min(j, 2), e))
        if recent:
            for ci, v in enumerate(dict.fromkeys(int(v) for v in tris[recent[0]])):
                for d in vert_cells[v]:
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        how.append(None)
                        typ.append(("V", ci))
        while nxt_t < T and placed[order[nxt_t]]:
            nxt_t += 1
        if nxt_t < T and order[nxt_t] not in cand:
            cand.append(order[nxt_t])
            how.append(None)
            typ.append(("T",))
        cand, how, typ = cand[:16], how[:16], typ[:16]
        hit = c in cand
        hw = None
        k = cand.index(c) if hit else -1
        for q in range(len(cand)):
            cx.bit(("c8", typ[q], prevt), q != k)
            if q == k:
                break
        if hit:
            hist["cand"] += 1
            kh.append(k)
            hw = how[k]
            prevt = typ[k]
        else:
            xc = [int(v) for v in tris[c]]
            sc = [v for v in xc if seen[v]]
            cx.bit(("c8seen", prevt[0]), not sc)
            if sc:
                s0 = min(sc)
                bases = [int(tris[r].min()) for r in recent[:4]]
                code_with_bases(cx, "c8m", s0, None, bases, V)
                lst = [d for d in vert_cells[s0] if not placed[d]
                       and min(int(u) for u in tris[d] if seen[u]) == s0]
                cx.unary(("c8i",), lst.index(c), len(lst))
                fwt.remove(int(tpos[c]))
                hist["seen"] = hist.get("seen", 0) + 1
            else:
                bases = [int(tpos[r]) for r in recent[:4]]
                code_ranked(cx, "c8x", int(tpos[c]), fwt, bases, succ=False)
                hist["expl"] += 1
            prevt = ("X",)
        if hit:
            fwt.remove(int(tpos[c]))
        # rotation
        x = [int(v) for v in tris[c]]
        isnew = [not seen[v] for v in x]
        nnew = len(set(v for v in x if not seen[v]))
        if nnew == 1:
            s5 = isnew.index(True)
        elif nnew == 2:
            s5 = isnew.index(False)
        elif nnew == 0:
            s5 = int(np.argmin(x))
        else:
            s5 = rot[tpos[c]]
        c5 = ("n", nnew)
        r5y.bit(("nz",) + c5, s5 != 0)
        if s5:
            r5y.bit(("two",) + c5, s5 == 2)
        for v in x:
            seen[v] = True
        if hw is not None:
            _, e, u, v = hw
            s = None
            for q in range(3):
                if x[q] == v and x[(q + 1) % 3] == u:
                    s = q
            if s is None:
                for q in range(3):
                    if x[q] == u and x[(q + 1) % 3] == v:
                        s = q + 3
            if s is None or s >= 3:  # same orientation across the edge: rare; code r
                cr8.bit(("r4e", "odd"), 1)
                r = rot[tpos[c]]
                cr8.bit(("r4nz", "t"), r != 0)
                if r:
                    cr8.bit(("r4two", "t"), r == 2)
            else:
                cr8.bit(("r4e", "odd"), 0)
                cr8.bit(("r4nz", e, hw[0]), s != 0)
                if s:
                    cr8.bit(("r4two", e, hw[0]), s == 2)
            # R6: the shared edge's position, context (edge, nnew); else R5's symbol
            s6 = s if s is not None and s < 3 else s5
            c6 = ("e", e, nnew) if s is not None and s < 3 else c5
        else:
            s6, c6 = s5, c5
        r6y.bit(("nz",) + c6, s6 != 0)
        if s6:
            r6y.bit(("two",) + c6, s6 == 2)
        if hw is not None:
            pass
        else:
            r = rot[tpos[c]]
            cr8.bit(("r4nz", "t"), r != 0)
            if r:
                cr8.bit(("r4two", "t"), r == 2)
        placed[c] = True
        if c in recent:
            recent.remove(c)
        recent.insert(0, c)
        del recent[8:]
    res["C8_chain_seen"] = cx.bits
    res["R6c8_edge_or_new"] = r6y.bits
    out["C8_hist"] = hist

    # ================= C6: as C4, but each candidate in turn is a binary "this one?"
    # decision whose context is the candidate's type (which recent cell, which edge
    # or corner) and the previous cell's type (a strip / quad-pair pattern is learnt).
    # C4 (below the next line) for reference: candidates across the edges of the recent
    # cells (in their input rotation), rotation coded in the same pass (R4) from the
    # position of the shared edge; explicit cells ranked among unplaced traversal
    # positions.
    cx = Bin()
    cr6 = Bin()  # rotation bits kept apart
    r5x = Bin()  # rotation from which corners are new (in input order) / min id
    r6x = Bin()  # shared edge if attached across one, else as r5
    seen = np.zeros(V, bool)
    placed = np.zeros(T, bool)
    fwt = Fenwick(T)
    recent = []
    nxt_t = 0
    prevt = ("X",)
    hist = {"cand": 0, "expl": 0}
    kh = []
    for i in range(T):
        c = i
        cand, how, typ = [], [], []
        for j, r in enumerate(recent):
            x = tris[r]
            for e in range(3):
                u, v = int(x[e]), int(x[(e + 1) % 3])
                if u == v:
                    continue
                for d in edge_cells.get((min(u, v), max(u, v)), ()):
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        how.append((min(j, 1), e, u, v))
                        typ.append(("E", min(j, 2), e))
        if recent:
            for ci, v in enumerate(dict.fromkeys(int(v) for v in tris[recent[0]])):
                for d in vert_cells[v]:
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        how.append(None)
                        typ.append(("V", ci))
        while nxt_t < T and placed[order[nxt_t]]:
            nxt_t += 1
        if nxt_t < T and order[nxt_t] not in cand:
            cand.append(order[nxt_t])
            how.append(None)
            typ.append(("T",))
        cand, how, typ = cand[:16], how[:16], typ[:16]
        hit = c in cand
        hw = None
        k = cand.index(c) if hit else -1
        for q in range(len(cand)):
            cx.bit(("c6", typ[q], prevt), q != k)
            if q == k:
                break
        if hit:
            hist["cand"] += 1
            kh.append(k)
            hw = how[k]
            prevt = typ[k]
        else:
            bases = [int(tpos[r]) for r in recent[:4]]
            code_ranked(cx, "c6x", int(tpos[c]), fwt, bases, succ=False)
            hist["expl"] += 1
            prevt = ("X",)
        if hit:
            fwt.remove(int(tpos[c]))
        # rotation
        x = [int(v) for v in tris[c]]
        isnew = [not seen[v] for v in x]
        nnew = len(set(v for v in x if not seen[v]))
        if nnew == 1:
            s5 = isnew.index(True)
        elif nnew == 2:
            s5 = isnew.index(False)
        elif nnew == 0:
            s5 = int(np.argmin(x))
        else:
            s5 = rot[tpos[c]]
        c5 = ("n", nnew)
        r5x.bit(("nz",) + c5, s5 != 0)
        if s5:
            r5x.bit(("two",) + c5, s5 == 2)
        for v in x:
            seen[v] = True
        if hw is not None:
            _, e, u, v = hw
            s = None
            for q in range(3):
                if x[q] == v and x[(q + 1) % 3] == u:
                    s = q
            if s is None:
                for q in range(3):
                    if x[q] == u and x[(q + 1) % 3] == v:
                        s = q + 3
            if s is None or s >= 3:  # same orientation across the edge: rare; code r
                cr6.bit(("r4e", "odd"), 1)
                r = rot[tpos[c]]
                cr6.bit(("r4nz", "t"), r != 0)
                if r:
                    cr6.bit(("r4two", "t"), r == 2)
            else:
                cr6.bit(("r4e", "odd"), 0)
                cr6.bit(("r4nz", e, hw[0]), s != 0)
                if s:
                    cr6.bit(("r4two", e, hw[0]), s == 2)
            # R6: the shared edge's position, context (edge, nnew); else R5's symbol
            s6 = s if s is not None and s < 3 else s5
            c6 = ("e", e, nnew) if s is not None and s < 3 else c5
        else:
            s6, c6 = s5, c5
        r6x.bit(("nz",) + c6, s6 != 0)
        if s6:
            r6x.bit(("two",) + c6, s6 == 2)
        if hw is not None:
            pass
        else:
            r = rot[tpos[c]]
            cr6.bit(("r4nz", "t"), r != 0)
            if r:
                cr6.bit(("r4two", "t"), r == 2)
        placed[c] = True
        if c in recent:
            recent.remove(c)
        recent.insert(0, c)
        del recent[8:]
    res["C6_input_chain"] = cx.bits
    res["R4c6_shared_edge"] = cr6.bits
    res["R6c6_edge_or_new"] = r6x.bits
    out["C6_hist"] = hist

    # ================= C4: input order, candidates across the edges of the recent
    # cells (in their input rotation), rotation coded in the same pass (R4) from the
    # position of the shared edge; explicit cells ranked among unplaced traversal
    # positions.
    cx = Bin()
    cr = Bin()  # rotation bits kept apart
    r5 = Bin()  # rotation from which corners are new (in input order) / min id
    r6 = Bin()  # shared edge if attached across one, else as r5
    seen = np.zeros(V, bool)
    placed = np.zeros(T, bool)
    fwt = Fenwick(T)
    recent = []
    nxt_t = 0
    prevk = 3
    hist = {"cand": 0, "expl": 0}
    kh = []
    for i in range(T):
        c = i
        cand, how = [], []
        for j, r in enumerate(recent):
            x = tris[r]
            for e in range(3):
                u, v = int(x[e]), int(x[(e + 1) % 3])
                if u == v:
                    continue
                for d in edge_cells.get((min(u, v), max(u, v)), ()):
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        how.append((min(j, 1), e, u, v))
        if recent:
            for v in dict.fromkeys(int(v) for v in tris[recent[0]]):
                for d in vert_cells[v]:
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        how.append(None)
        while nxt_t < T and placed[order[nxt_t]]:
            nxt_t += 1
        if nxt_t < T and order[nxt_t] not in cand:
            cand.append(order[nxt_t])
            how.append(None)
        cand, how = cand[:16], how[:16]
        ctx = (min(len(cand), 3), prevk)
        hit = c in cand
        cx.bit(("c4hit", ctx), not hit)
        hw = None
        if hit:
            k = cand.index(c)
            cx.unary(("c4k", prevk, len(cand) >= 3), k, len(cand))
            hist["cand"] += 1
            kh.append(k)
            hw = how[k]
            prevk = min(k, 2)
        else:
            bases = [int(tpos[r]) for r in recent[:4]]
            code_ranked(cx, "c4x", int(tpos[c]), fwt, bases, succ=False)
            hist["expl"] += 1
            prevk = 3
        if hit:
            fwt.remove(int(tpos[c]))
        # rotation
        x = [int(v) for v in tris[c]]
        isnew = [not seen[v] for v in x]
        nnew = len(set(v for v in x if not seen[v]))
        if nnew == 1:
            s5 = isnew.index(True)
        elif nnew == 2:
            s5 = isnew.index(False)
        elif nnew == 0:
            s5 = int(np.argmin(x))
        else:
            s5 = rot[tpos[c]]
        c5 = ("n", nnew)
        r5.bit(("nz",) + c5, s5 != 0)
        if s5:
            r5.bit(("two",) + c5, s5 == 2)
        for v in x:
            seen[v] = True
        if hw is not None:
            _, e, u, v = hw
            s = None
            for q in range(3):
                if x[q] == v and x[(q + 1) % 3] == u:
                    s = q
            if s is None:
                for q in range(3):
                    if x[q] == u and x[(q + 1) % 3] == v:
                        s = q + 3
            if s is None or s >= 3:  # same orientation across the edge: rare; code r
                cr.bit(("r4e", "odd"), 1)
                r = rot[tpos[c]]
                cr.bit(("r4nz", "t"), r != 0)
                if r:
                    cr.bit(("r4two", "t"), r == 2)
            else:
                cr.bit(("r4e", "odd"), 0)
                cr.bit(("r4nz", e, hw[0]), s != 0)
                if s:
                    cr.bit(("r4two", e, hw[0]), s == 2)
            # R6: the shared edge's position, context (edge, nnew); else R5's symbol
            s6 = s if s is not None and s < 3 else s5
            c6 = ("e", e, nnew) if s is not None and s < 3 else c5
        else:
            s6, c6 = s5, c5
        r6.bit(("nz",) + c6, s6 != 0)
        if s6:
            r6.bit(("two",) + c6, s6 == 2)
        if hw is not None:
            pass
        else:
            r = rot[tpos[c]]
            cr.bit(("r4nz", "t"), r != 0)
            if r:
                cr.bit(("r4two", "t"), r == 2)
        placed[c] = True
        if c in recent:
            recent.remove(c)
        recent.insert(0, c)
        del recent[8:]
    res["C4_input_edges"] = cx.bits

    # ================= C7: C6's chain of typed candidates + C5's min-id explicit branch
    # C5 (vertex ids known first, as scheme B): C4's candidates; a
    # miss codes the cell's min input id as a difference from the min id of one of
    # the 4 most recent cells (best base, index + wrapped difference), then the index
    # among the unplaced cells with that min id (in traversal order).
    cx = Bin()
    placed = np.zeros(T, bool)
    recent = []
    nxt_t = 0
    prevk = ("X",)
    mins = tris.min(1)
    by_min = {}
    for t in order:  # traversal order
        by_min.setdefault(int(mins[t]), []).append(t)
    for i in range(T):
        c = i
        cand, typ = [], []
        for j, r in enumerate(recent):
            x = tris[r]
            for e in range(3):
                u, v = int(x[e]), int(x[(e + 1) % 3])
                if u == v:
                    continue
                for d in edge_cells.get((min(u, v), max(u, v)), ()):
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        typ.append(("E", min(j, 2), e))
        if recent:
            for ci, v in enumerate(dict.fromkeys(int(v) for v in tris[recent[0]])):
                for d in vert_cells[v]:
                    if not placed[d] and d not in cand:
                        cand.append(d)
                        typ.append(("V", ci))
        while nxt_t < T and placed[order[nxt_t]]:
            nxt_t += 1
        if nxt_t < T and order[nxt_t] not in cand:
            cand.append(order[nxt_t])
            typ.append(("T",))
        cand, typ = cand[:16], typ[:16]
        hit = c in cand
        k = cand.index(c) if hit else -1
        for q in range(len(cand)):
            cx.bit(("c7", typ[q], prevk), q != k)
            if q == k:
                break
        if hit:
            prevk = typ[k]
        else:
            m = int(mins[c])
            bases = [int(mins[r]) for r in recent[:4]]
            code_with_bases(cx, "c7m", m, None, bases, V)
            lst = [d for d in by_min[m] if not placed[d]]
            cx.unary(("c7i",), lst.index(c), len(lst))
            prevk = ("X",)
        placed[c] = True
        if c in recent:
            recent.remove(c)
        recent.insert(0, c)
        del recent[8:]
    res["C7_chain_minid"] = cx.bits

    # ================= C5 (vertex ids known first, as scheme B): C4's candidates; a
    # miss codes the cell's min input id as a difference from the min id of one of
    # the 4 most recent cells (best base, index + wrapped difference), then the index
    # among the unplaced cells with that min id (in traversal order).
    cx = Bin()
    placed = np.zeros(T, bool)
    recent = []
    nxt_t = 0
    prevk = 3
    mins = tris.min(1)
    by_min = {}
    for t in order:  # traversal order
        by_min.setdefault(int(mins[t]), []).append(t)
    for i in range(T):
        c = i
        cand = []
        for r in recent:
            x = tris[r]
            for e in range(3):
                u, v = int(x[e]), int(x[(e + 1) % 3])
                if u == v:
                    continue
                for d in edge_cells.get((min(u, v), max(u, v)), ()):
                    if not placed[d] and d not in cand:
                        cand.append(d)
        if recent:
            for v in dict.fromkeys(int(v) for v in tris[recent[0]]):
                for d in vert_cells[v]:
                    if not placed[d] and d not in cand:
                        cand.append(d)
        while nxt_t < T and placed[order[nxt_t]]:
            nxt_t += 1
        if nxt_t < T and order[nxt_t] not in cand:
            cand.append(order[nxt_t])
        cand = cand[:16]
        ctx = (min(len(cand), 3), prevk)
        hit = c in cand
        cx.bit(("c5hit", ctx), not hit)
        if hit:
            k = cand.index(c)
            cx.unary(("c5k", prevk, len(cand) >= 3), k, len(cand))
            prevk = min(k, 2)
        else:
            m = int(mins[c])
            bases = [int(mins[r]) for r in recent[:4]]
            code_with_bases(cx, "c5m", m, None, bases, V)
            lst = [d for d in by_min[m] if not placed[d]]
            cx.unary(("c5i",), lst.index(c), len(lst))
            prevk = 3
        placed[c] = True
        if c in recent:
            recent.remove(c)
        recent.insert(0, c)
        del recent[8:]
    res["C5_input_edges_minid"] = cx.bits
    res["R4_shared_edge"] = cr.bits
    res["R5_new_corner"] = r5.bits
    res["R6_edge_or_new"] = r6.bits
    out["C4_hist"] = hist
    out["C4_idx_hist"] = np.bincount(kh, minlength=6)[:6].tolist()

    # ================= rotation of each input cell against the traversal's storage
    # (orientation is always kept: the traversal only rotates).
    # R0: the traversal's r itself (0,1,2) with the encoding-3 style contexts
    # R1: relative to the corner with the smallest input id
    # R2: relative to the corner whose vertex appears first in the traversal (min new id)
    # R3: R1 with the previous cell's (input order) rotation class as context
    rr = {}
    rel_min = []
    rel_new = []
    for t in range(T):
        x = [int(v) for v in tris[t]]
        rel_min.append(int(np.argmin(x)))
        rel_new.append(int(np.argmin([new_of[v] for v in x])))
    for nm, seq, usectx in (("R0_trav_r", [rot[tpos[t]] for t in range(T)], False),
                            ("R1_min_input_id", rel_min, False),
                            ("R2_min_trav_id", rel_new, False),
                            ("R3_min_input_id_ctx", rel_min, True)):
        cx = Bin()
        pr = 0
        for t in range(T):
            r = seq[t]
            c = pr if usectx else 0
            cx.bit(("nz", c), r != 0)
            if r:
                cx.bit(("two", c), r == 2)
            pr = r
        rr[nm] = cx.bits
    res.update(rr)

    # ---- combinations the decoder can realise
    R_ids = min(res["R1_min_input_id"], res["R3_min_input_id_ctx"])
    V2 = min(res["V2r_trav_nb_ranked"], res["V2rp_trav_nb_ranked_par"])
    V3 = min(res["V3r_input_fa_ranked"], res["V3rp_input_fa_ranked_par"])
    C46 = min(res["C4_input_edges"] + min(res["R5_new_corner"], res["R6_edge_or_new"]),
              res["C6_input_chain"] + min(res["R5_new_corner"], res["R6c6_edge_or_new"]))
    combos = {
        # vertices first (traversal order), then cells (traversal order), rotation by ids
        "A: V2r + C2 + R1/3": V2 + res["C2_trav_nb"] + R_ids,
        # vertices first, then cells in input order with the min-id key candidate
        "B: V2r + C3k + R1/3": V2 + res["C3k_input_adj_key"] + R_ids,
        "B2: V2r + C4 + R4": V2 + res["C4_input_edges"] + res["R4_shared_edge"],
        "B3: V2r + C5 + R6": V2 + res["C5_input_edges_minid"] + res["R6_edge_or_new"],
        # cells (and rotations) first in input order, then vertex ids by first appearance
        "C: C4 + R4 + V3r": res["C4_input_edges"] + res["R4_shared_edge"] + V3,
        # per cell interleaved: cell, rotation (R5/R6 use the ids of earlier cells),
        # then its new vertices' ids
        "D: C4 + R5/6 + V3r": res["C4_input_edges"] + min(res["R5_new_corner"], res["R6_edge_or_new"]) + V3,
        "D6: C4|C6 + R5/6 + V3": C46 + V3,
        "D8: C8 + R6 + V3": res["C8_chain_seen"] + min(res["R5_new_corner"], res["R6c8_edge_or_new"]) + V3,
        "B6: V2 + C4|C6 + R5/6": C46 + V2,
        "B7: V2 + C5|C7 + R5/6": V2 + min(res["C5_input_edges_minid"], res["C7_chain_minid"]) + min(res["R5_new_corner"], res["R6_edge_or_new"], res["R6c6_edge_or_new"]),
        # cells first, ids in canonical corner order, then rotation from the ids
        "C2: C4 + V3rc + R1/3": res["C4_input_edges"] + res["V3rc_fa_canon_ranked"] + R_ids,
    }
    bestc = min(combos, key=combos.get)
    out["bits"] = {k: v / T for k, v in res.items()}
    out["combos"] = {k: v / T for k, v in combos.items()}
    out["best_combo"] = bestc
    out["best_perm_rot"] = combos[bestc] / T
    out["lb_V"] = lg_fact(V) / T
    out["lb_T"] = lg_fact(T) / T
    out["lb"] = out["lb_V"] + out["lb_T"]
    return out


def main():
    global SHUFFLE
    allr = []
    args = sys.argv[1:]
    if args and args[0] == "--shuffle":
        SHUFFLE = True
        args = args[1:]
    for name in args:
        r = analyse(name)
        print(json.dumps(r, indent=1), flush=True)
        allr.append(r)
    json.dump(allr, open(os.path.join(os.environ.get("CONN_OUT", "/tmp"), "results%s.json") % ("_shuffled" if SHUFFLE else ""), "w"), indent=1)


if __name__ == "__main__":
    main()
