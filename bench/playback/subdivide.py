#!/usr/bin/env python3
"""A large real animation for the playback benchmark (issue 18, item 3): a shared data
set's triangles split 1-to-4 at their edge midpoints LEVELS times, every frame's new
vertices at the midpoints of the old ones, so the motion is the captured one and the
vertex count grows about 4x per level (samba: 9971 -> 39848 -> 159326 vertices).

    subdivide.py DATA_DIR NAME LEVELS OUT_STEM      writes OUT_STEM.obj and OUT_STEM.pc2

The PC2 is written frame by frame (175 frames of 159k vertices: 335 MB).
"""
import struct
import sys

import numpy as np



def read_obj_triangles(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            p = line.split()
            if not p:
                continue
            if p[0] == "v":
                verts.append([float(x) for x in p[1:4]])
            elif p[0] == "f":
                ids = [int(x.split("/")[0]) - 1 for x in p[1:]]
                for i in range(1, len(ids) - 1):  # a fan, as libstm triangulates
                    faces.append((ids[0], ids[i], ids[i + 1]))
    return np.array(verts), np.array(faces, dtype=np.int64)


def read_pc2(path):
    with open(path, "rb") as f:
        head = f.read(32)
        _, _, nv, _, _, nf = struct.unpack("<12siiffi", head)
        data = np.frombuffer(f.read(nf * nv * 12), dtype="<f4")
    return data.reshape(nf, nv, 3)


def split(faces, nv):
    """One 1-to-4 split: the new faces and, per new vertex, its two parents."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(e, axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    t = len(faces)
    m01, m12, m20 = nv + inv[:t], nv + inv[t:2 * t], nv + inv[2 * t:]
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    new = np.concatenate([np.stack([a, m01, m20], 1), np.stack([m01, b, m12], 1),
                          np.stack([m20, m12, c], 1), np.stack([m01, m12, m20], 1)])
    return new, uniq


def main():
    data, name, levels, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    _, faces = read_obj_triangles(f"{data}/{name}/{name}.obj")
    frames = read_pc2(f"{data}/{name}/{name}.pc2")
    nv = frames.shape[1]
    parents = []
    for _ in range(levels):
        faces, par = split(faces, nv)
        parents.append(par)
        nv += len(par)
    with open(out + ".pc2", "wb") as f:
        f.write(b"POINTCACHE2\0")
        f.write(struct.pack("<iiffi", 1, nv, 0.0, 1.0, len(frames)))
        for fr in frames:
            x = fr.astype(np.float32)
            for par in parents:
                x = np.concatenate([x, 0.5 * (x[par[:, 0]] + x[par[:, 1]])]).astype(np.float32)
            f.write(x.astype("<f4").tobytes())
    x = frames[0].astype(np.float32)
    for par in parents:
        x = np.concatenate([x, 0.5 * (x[par[:, 0]] + x[par[:, 1]])])
    with open(out + ".obj", "w") as f:
        f.write("".join("v %.7g %.7g %.7g\n" % tuple(v) for v in x))
        f.write("".join("f %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in faces))
    print(f"{name} subdivided {levels}x: {nv} vertices, {len(faces)} triangles, "
          f"{len(frames)} frames")


if __name__ == "__main__":
    main()
