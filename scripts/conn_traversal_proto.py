#!/usr/bin/env python3
"""Prototype of CONN encoding 3 (the traversal coder of libstm/src/coding/conn_traversal.c).

Reorders a triangle mesh by a gate-driven traversal, then estimates the cost of coding it
with adaptive binary contexts (the 12-bit, 1/32 models of range_coder.h), without writing
bits: bits = sum of -log2 P(bit) as the model stood.  Usage:
    conn_traversal_proto.py MESH.obj [...]
"""
import math
import sys
from collections import deque

import numpy as np


class Ctx:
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


def load_obj(path):
    tris = []
    for line in open(path):
        if line.startswith("f "):
            ids = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
            for k in range(1, len(ids) - 1):
                tris.append((ids[0], ids[k], ids[k + 1]))
    return np.array(tris, dtype=np.int64)


def reorder(tris, lifo):
    """The traversal: returns the triangles in coding order, rotated so that a triangle
    attached through gate (a, b) reads (b, a, w) (or (a, b, w) when flipped)."""
    nt = len(tris)
    inc = {}
    for t, (x, y, z) in enumerate(tris):
        for v in {x, y, z}:
            inc.setdefault(v, []).append(t)
    done = np.zeros(nt, bool)
    count = {}
    out = []
    gates = deque()
    seed = 0

    def ekey(a, b):
        return (a, b) if a < b else (b, a)

    def emit(tri):
        out.append(tri)
        p = tri
        for i in range(3):
            a, b = p[i], p[(i + 1) % 3]
            if a != b:
                count[ekey(a, b)] = count.get(ekey(a, b), 0) + 1
        # gates of the new triangle, pushed in order (p1,p2), (p2,p0) after the gate
        return p

    while len(out) < nt:
        if not gates:
            while done[seed]:
                seed += 1
            done[seed] = True
            p = tuple(tris[seed])
            emit(p)
            for i in range(3):
                if p[i] != p[(i + 1) % 3]:
                    gates.append((p[i], p[(i + 1) % 3]))
            continue
        a, b = gates.pop() if lifo else gates.popleft()
        if count.get(ekey(a, b), 0) >= 2:
            continue
        la, lb = inc[a], inc[b]
        lst = la if len(la) <= len(lb) else lb
        found = -1
        for t in lst:
            if not done[t] and a in tris[t] and b in tris[t]:
                found = t
                break
        if found < 0:
            continue
        done[found] = True
        x, y, z = tris[found]
        cyc = [(x, y, z), (y, z, x), (z, x, y)]
        p = None
        for c in cyc:
            if c[0] == b and c[1] == a:
                p = c
        if p is None:
            for c in cyc:
                if c[0] == a and c[1] == b:
                    p = c
        if p is None:  # degenerate: keep as is
            p = (x, y, z)
        emit(p)
        w = p[2]
        for e in ((p[1], w), (w, p[0])):
            if e[0] != e[1]:
                gates.append(e)
    # first-appearance numbering
    remap = {}
    for p in out:
        for v in p:
            if v not in remap:
                remap[v] = len(remap)
    return [tuple(remap[v] for v in p) for p in out]


def cost(tris, lifo, V):
    """Codes the (reordered) triangles as the C coder would and returns the bits."""
    cx = Ctx()
    count = {}
    nbr = {}  # vertex -> list of neighbours, most recent first
    gates = deque()
    next_new = 0
    explicit = 0
    stats = {"new": 0, "cand": 0, "expl": 0, "seed": 0}

    def ekey(a, b):
        return (a, b) if a < b else (b, a)

    def link(a, b):
        l = nbr.setdefault(a, [])
        if b in l:
            l.remove(b)
        l.insert(0, b)

    def add(p):
        for i in range(3):
            a, b = p[i], p[(i + 1) % 3]
            if a != b:
                count[ekey(a, b)] = count.get(ekey(a, b), 0) + 1
                link(a, b)
                link(b, a)

    def code_vertex(w, a, b, ctxname):
        nonlocal next_new
        # candidates: open neighbours of b, then of a, then other neighbours
        cand = []
        if a is not None:
            for src, op in ((b, True), (a, True), (b, False), (a, False)):
                for u in nbr.get(src, []):
                    if u in (a, b) or u in cand:
                        continue
                    if op != (count.get(ekey(src, u), 0) == 1):
                        continue
                    cand.append(u)
                    if len(cand) >= 8:
                        break
                if len(cand) >= 8:
                    break
        shared = 0
        isnew = w == next_new
        ctx = (ctxname, min(len(cand), 2))
        cx.bit(("new",) + ctx, not isnew)
        if isnew:
            next_new += 1
            stats["new"] += 1
            return
        if cand:
            hit = w in cand
            cx.bit(("hit",) + ctx, not hit)
            if hit:
                k = cand.index(w)
                for i in range(len(cand) - 1):
                    cx.bit(("idx", i), k > i)
                    if k == i:
                        break
                stats["cand"] += 1
                return
        stats["expl"] += 1
        d = next_new - 1 - w
        cx.bits += 2 * math.log2(d + 1) + 1 if d >= 0 else 32
        next_new = max(next_new, w + 1)

    i = 0
    n = len(tris)
    while i < n:
        p = tris[i]
        if not gates:
            stats["seed"] += 1
            for j in range(3):
                code_vertex(p[j], None, None, "seed")
            add(p)
            for j in range(3):
                if p[j] != p[(j + 1) % 3]:
                    gates.append((p[j], p[(j + 1) % 3]))
            i += 1
            continue
        a, b = gates.pop() if lifo else gates.popleft()
        c = count.get(ekey(a, b), 0)
        if c >= 2:
            continue
        att = p[0] == b and p[1] == a
        cx.bit(("attach", len(gates) > 0), not att)
        if not att:
            continue
        code_vertex(p[2], a, b, "att")
        add(p)
        w = p[2]
        for e in ((p[1], w), (w, p[0])):
            if e[0] != e[1]:
                gates.append(e)
        i += 1
    return cx.bits, stats


def main():
    for path in sys.argv[1:]:
        tris = load_obj(path)
        V = int(tris.max()) + 1
        for lifo in (True, False):
            r = reorder(tris, lifo)
            bits, st = cost(r, lifo, V)
            print("%-14s %s T=%6d  %.3f bits/tri  %s" % (
                path.split("/")[-1], "lifo" if lifo else "fifo", len(tris),
                bits / len(tris), st))


if __name__ == "__main__":
    main()
