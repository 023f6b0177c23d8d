#!/usr/bin/env python3
"""The meshes of issue 19 (rows 1-4) whose prediction work grew with the square of
their triangles, and a grid of as many triangles to compare with: a rest OBJ and a
10-frame PC2 of a small motion each.

    gen_meshes.py KIND N OUT_STEM      KIND: fan | polygon | repeat | dense | grid

fan: N triangles around one vertex; polygon: one face of N corners; repeat: N
triangles over 8 vertices (7 distinct ones, repeated); dense: N random triangles over
64 vertices; grid: a square grid of about N triangles.
"""
import struct
import sys

import numpy as np


def write_pc2(path, frames):
    count, verts, _ = frames.shape
    with open(path, "wb") as f:
        f.write(b"POINTCACHE2\0")
        f.write(struct.pack("<iiffi", 1, verts, 0.0, 1.0, count))
        f.write(frames.astype("<f4").tobytes())


def write_obj(path, verts, faces):
    with open(path, "w") as f:
        for v in verts:
            f.write("v %.6f %.6f %.6f\n" % tuple(v))
        for face in faces:
            f.write("f " + " ".join(str(i + 1) for i in face) + "\n")


def mesh(kind, n):
    if kind in ("fan", "polygon"):
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        rim = np.c_[np.cos(ang), np.sin(ang), 0 * ang]
        if kind == "polygon":
            return rim, [tuple(range(n))]
        return np.vstack([[0, 0, 0], rim]), [(0, 1 + i, 1 + (i + 1) % n) for i in range(n)]
    if kind == "repeat":
        verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, .2], [2, 0, 0], [0, 2, 0],
                          [2, 2, .1], [1, 2, .3]], float)
        base = [(0, 1, 2), (1, 3, 2), (1, 4, 3), (2, 3, 7), (2, 7, 5), (3, 4, 6), (3, 6, 7)]
        return verts, [base[i % len(base)] for i in range(n)]
    if kind == "dense":
        rng = np.random.default_rng(1)
        verts = rng.random((64, 3))
        faces = []
        while len(faces) < n:
            a, b, c = (int(x) for x in rng.integers(0, 64, 3))
            if a != b and b != c and a != c:
                faces.append((a, b, c))
        return verts, faces
    if kind == "grid":
        k = int(np.sqrt(n / 2)) + 1
        xs, ys = np.meshgrid(np.arange(k), np.arange(k))
        verts = np.c_[xs.ravel(), ys.ravel(), 0 * xs.ravel()].astype(float) / k
        faces = []
        for j in range(k - 1):
            for i in range(k - 1):
                a = j * k + i
                faces += [(a, a + 1, a + k), (a + 1, a + k + 1, a + k)]
        return verts, faces[:n]
    raise SystemExit("unknown kind " + kind)


def main():
    kind, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    verts, faces = mesh(kind, n)
    t = np.arange(10)[:, None, None]
    frames = verts[None] + 0.01 * np.sin(t * 0.3 + verts[None, :, :1] * 3)
    write_obj(out + ".obj", verts, faces)
    write_pc2(out + ".pc2", frames)
    print("%s %d: %d vertices, %d cells" % (kind, n, len(verts), len(faces)))


if __name__ == "__main__":
    main()
