#!/usr/bin/env pvpython
"""anim2pvd: write an OBJ mesh + PC2 point cache as a .pvd series of zlib-compressed
.vtu (or .vtp) files, the way ParaView writes a temporal data set.  Used by the
plugin's tests and benchmark to build the "what scientists have today" input.

    pvpython anim2pvd.py mesh.obj anim.pc2 out.pvd [--frames N] [--polydata]
"""
import argparse
import os
import struct
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pvd2stm  # noqa: E402  (write_vtk_xml, write_pvd)


def read_obj(path):
    """Vertices [V, 3] and faces (lists of 0-based ids) of an OBJ file."""
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                ids = []
                for tok in line.split()[1:]:
                    i = int(tok.split("/")[0])
                    ids.append(i - 1 if i > 0 else len(verts) + i)
                faces.append(ids)
    return np.asarray(verts, dtype=np.float32), faces


def read_pc2(path, max_frames=None):
    """Frames [F, V, 3] float32 of a POINTCACHE2 file, and its times."""
    with open(path, "rb") as f:
        sig, _version, num_points, start, rate, num_samples = struct.unpack(
            "<12siiffi", f.read(32))
        if not sig.startswith(b"POINTCACHE2"):
            raise ValueError("%s is not a PC2 file" % path)
        n = num_samples if max_frames is None else min(num_samples, max_frames)
        data = np.fromfile(f, dtype="<f4", count=n * num_points * 3)
    return data.reshape(n, num_points, 3), [start + rate * i for i in range(n)]


def write_sheet(obj_path, pc2_path, nx=20, ny=12, frames=60, start=2.0, rate=0.5):
    """A synthetic waving sheet as OBJ (quads) + PC2, times start + rate * f (tests)."""
    with open(obj_path, "w") as f:
        for j in range(ny):
            for i in range(nx):
                f.write("v %g %g 0\n" % (i / (nx - 1), j / (ny - 1)))
        for j in range(ny - 1):
            for i in range(nx - 1):
                a = j * nx + i + 1
                f.write("f %d %d %d %d\n" % (a, a + 1, a + nx + 1, a + nx))
    x, y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 1, ny))
    data = np.zeros((frames, ny * nx, 3), dtype="<f4")
    for t in range(frames):
        data[t, :, 0] = x.ravel()
        data[t, :, 1] = y.ravel()
        data[t, :, 2] = 0.2 * np.sin(5 * x.ravel() + 0.2 * t) * (1 + y.ravel())
    with open(pc2_path, "wb") as f:
        f.write(struct.pack("<12siiffi", b"POINTCACHE2\0", 1, nx * ny, start, rate, frames))
        f.write(data.tobytes())


def build(faces, polydata):
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData, vtkUnstructuredGrid
    offsets = np.zeros(len(faces) + 1, dtype=np.int64)
    offsets[1:] = np.cumsum([len(c) for c in faces])
    conn = np.fromiter((i for c in faces for i in c), dtype=np.int64, count=int(offsets[-1]))
    cells = vtkCellArray()
    cells.SetData(numpy_support.numpy_to_vtkIdTypeArray(offsets, deep=1),
                  numpy_support.numpy_to_vtkIdTypeArray(conn, deep=1))
    if polydata:
        data = vtkPolyData()
        data.SetPolys(cells)
        return data
    types = np.array([5 if len(c) == 3 else 9 if len(c) == 4 else 7 for c in faces],
                     dtype=np.uint8)
    data = vtkUnstructuredGrid()
    data.SetCells(numpy_support.numpy_to_vtk(types, deep=1), cells)
    return data


def write_series(frames, times, faces, pvd_path, polydata=False, dtype=np.float32):
    """Frames [F, V, 3] as a .pvd series; `dtype` is the points' VTK precision
    (float32, as ParaView writes by default, or float64)."""
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonCore import vtkPoints
    data = build(faces, polydata)
    stem = os.path.splitext(os.path.basename(pvd_path))[0]
    base = os.path.dirname(os.path.abspath(pvd_path))
    os.makedirs(os.path.join(base, stem), exist_ok=True)
    ext = ".vtp" if polydata else ".vtu"
    files = []
    for i, xyz in enumerate(frames):
        pts = vtkPoints()
        pts.SetData(numpy_support.numpy_to_vtk(np.ascontiguousarray(xyz, dtype=dtype),
                                               deep=1))
        data.SetPoints(pts)
        rel = "%s/%s_%06d%s" % (stem, stem, i, ext)
        pvd2stm.write_vtk_xml(data, os.path.join(base, rel))
        files.append(rel)
    pvd2stm.write_pvd(pvd_path, times, files)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("obj")
    p.add_argument("pc2")
    p.add_argument("output", help=".pvd to write")
    p.add_argument("--frames", type=int, help="only the first N frames")
    p.add_argument("--polydata", action="store_true", help=".vtp files instead of .vtu")
    a = p.parse_args()
    _, faces = read_obj(a.obj)
    frames, times = read_pc2(a.pc2, a.frames)
    write_series(frames, times, faces, a.output, a.polydata)
    print("%s: %d frames, %d vertices, %d bytes" % (a.output, len(frames), frames.shape[1],
                                                  pvd2stm.series_bytes(a.output)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
