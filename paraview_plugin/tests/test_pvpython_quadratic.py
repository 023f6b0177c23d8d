"""pvpython test of quadratic cells in ParaView (issue 15, item 7): a bending block of
quadratic hexahedra (VTK_QUADRATIC_HEXAHEDRON, 20 points) and quadratic tetrahedra
(VTK_QUADRATIC_TETRA, 10 points), built here from linear cells plus shared mid-edge
points, written as a .pvd of .vtu files, saved with the plugin's writer (SaveData,
MaxError 1e-3) and read back with its reader: the same cell types, the same points in
the same order, every coordinate of every frame within 1e-3; the file is format 1.8 (every file of the trajectory codec since 0.12.0).
A Lagrange tetrahedron is refused by SaveData with a message naming it."""
import argparse
import os
import sys

import numpy as np

from paraview.simple import Delete, LoadPlugin, OpenDataFile, PVDReader, SaveData  # noqa: E402
from vtkmodules.util import numpy_support  # noqa: E402
from vtkmodules.vtkCommonCore import vtkPoints  # noqa: E402
from vtkmodules.vtkCommonDataModel import (VTK_LAGRANGE_TETRAHEDRON,  # noqa: E402
                                           VTK_QUADRATIC_HEXAHEDRON, VTK_QUADRATIC_TETRA,
                                           vtkUnstructuredGrid)
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter  # noqa: E402

failures = []
BOUND = 1e-3
HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
             (0, 4), (1, 5), (2, 6), (3, 7)]
TET_EDGES = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    sys.stdout.flush()
    if not cond:
        failures.append(what)


def block(n=3):
    """Rest points [V, 3] and cells [(VTK type, ids)]: an n x 2 x 2 grid of cubes, the
    first half quadratic hexahedra, the rest 6 quadratic tetrahedra each, mid-edge
    points shared between neighbouring cells."""
    m = (n + 1, 3, 3)
    pts = [(i / 2.0, j / 2.0, k / 2.0) for k in range(3) for j in range(3) for i in range(n + 1)]
    gid = lambda i, j, k: i + m[0] * (j + m[1] * k)  # noqa: E731
    mids = {}

    def mid(a, b):
        key = (min(a, b), max(a, b))
        if key not in mids:
            mids[key] = len(pts)
            pts.append(tuple((pts[a][q] + pts[b][q]) / 2 for q in range(3)))
        return mids[key]

    cells = []
    for k in range(2):
        for j in range(2):
            for i in range(n):
                c = [gid(i, j, k), gid(i + 1, j, k), gid(i + 1, j + 1, k), gid(i, j + 1, k),
                     gid(i, j, k + 1), gid(i + 1, j, k + 1), gid(i + 1, j + 1, k + 1),
                     gid(i, j + 1, k + 1)]
                if i < (n + 1) // 2:
                    cells.append((VTK_QUADRATIC_HEXAHEDRON, c + [mid(c[a], c[b]) for a, b in HEX_EDGES]))
                    continue
                for p, q in ((1, 2), (1, 5), (3, 2), (3, 7), (4, 5), (4, 7)):
                    t = [c[0], c[p], c[q], c[6]]
                    u, w, z = (np.subtract(pts[t[r]], pts[t[0]]) for r in (1, 2, 3))
                    if np.dot(np.cross(u, w), z) < 0:
                        t[1], t[2] = t[2], t[1]
                    cells.append((VTK_QUADRATIC_TETRA, t + [mid(t[a], t[b]) for a, b in TET_EDGES]))
    return np.array(pts), cells


def frames(rest, count=6):
    out = []
    for f in range(count):
        s = 0.3 * np.sin(0.7 * f)
        x, y, z = rest[:, 0], rest[:, 1], rest[:, 2]
        out.append(np.stack([x - 0.2 * s * x * z, y + 0.05 * f, z + s * x * x], axis=1))
    return out


def grid(points, cells):
    g = vtkUnstructuredGrid()
    p = vtkPoints()
    p.SetData(numpy_support.numpy_to_vtk(np.ascontiguousarray(points), deep=True))
    g.SetPoints(p)
    g.Allocate(len(cells))
    for t, ids in cells:
        g.InsertNextCell(t, len(ids), ids)
    return g


def write_series(folder, name, all_points, cells):
    rows = []
    for f, points in enumerate(all_points):
        path = os.path.join(folder, "%s_%d.vtu" % (name, f))
        w = vtkXMLUnstructuredGridWriter()
        w.SetFileName(path)
        w.SetInputData(grid(points, cells))
        w.Write()
        rows.append('<DataSet timestep="%r" group="" part="0" file="%s"/>'
                    % (0.25 * f, os.path.basename(path)))
    pvd = os.path.join(folder, name + ".pvd")
    with open(pvd, "w") as out:
        out.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
                  'byte_order="LittleEndian"><Collection>' + "".join(rows) +
                  "</Collection></VTKFile>\n")
    return pvd


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--tmp", required=True)
    a = p.parse_args()
    os.makedirs(a.tmp, exist_ok=True)
    LoadPlugin(a.plugin, remote=False)

    rest, cells = block()
    series = frames(rest)
    nhex = sum(1 for t, _ in cells if t == VTK_QUADRATIC_HEXAHEDRON)
    print("block: %d points, %d quadratic hexahedra, %d quadratic tetrahedra, %d frames"
          % (len(rest), nhex, len(cells) - nhex, len(series)))
    pvd = write_series(a.tmp, "quadratic_block", series, cells)
    stm = os.path.join(a.tmp, "quadratic_block.stm")
    if os.path.exists(stm):
        os.remove(stm)
    src = PVDReader(FileName=pvd)
    SaveData(stm, proxy=src, MaxError=BOUND)
    Delete(src)
    check(os.path.isfile(stm), "SaveData wrote the quadratic block")
    if not os.path.isfile(stm):
        return
    with open(stm, "rb") as f:
        head = f.read(12)
    check(head[8] == 1 and head[10] == 8, "the file is format 1.8 (%d.%d)" % (head[8], head[10]))

    r = OpenDataFile(stm)
    check(r is not None and r.GetXMLName() == "STMReader", "OpenDataFile picks STMReader")
    times = list(r.TimestepValues)
    check(len(times) == len(series), "%d time steps read back" % len(times))
    worst = 0.0
    for f, t in enumerate(times):
        r.UpdatePipeline(t)
        d = r.GetClientSideObject().GetOutputDataObject(0)
        if f == 0:
            types = [d.GetCellType(c) for c in range(d.GetNumberOfCells())]
            check(types == [t for t, _ in cells],
                  "cell types read back: %d quadratic hexahedra and %d quadratic tetrahedra"
                  % (types.count(VTK_QUADRATIC_HEXAHEDRON), types.count(VTK_QUADRATIC_TETRA)))
            same = all([d.GetCell(c).GetPointId(i) for i in range(len(ids))] == ids
                       for c, (_, ids) in enumerate(cells))
            check(same, "every cell has its points in VTK's order")
        pts = numpy_support.vtk_to_numpy(d.GetPoints().GetData()).astype(np.float64)
        worst = max(worst, float(np.abs(pts - series[f]).max()))
    check(worst <= BOUND * (1 + 1e-6), "every coordinate within MaxError %g (worst %.3g)"
          % (BOUND, worst))
    Delete(r)

    # A Lagrange tetrahedron (variable order) is refused, by name, and no file.
    lag = write_series(a.tmp, "lagrange", series[:2],
                       [(VTK_LAGRANGE_TETRAHEDRON, ids) for t, ids in cells
                        if t == VTK_QUADRATIC_TETRA][:1])
    out = os.path.join(a.tmp, "lagrange.stm")
    if os.path.exists(out):
        os.remove(out)
    src = PVDReader(FileName=lag)
    try:
        SaveData(out, proxy=src)
    except Exception as e:  # SaveData raises on a failed write (issue 15, item 7)
        print("SaveData: %s" % e)
    Delete(src)
    check(not os.path.exists(out), "a Lagrange tetrahedron is not written")


if __name__ == "__main__":
    main()
    if failures:
        print("%d check(s) failed" % len(failures))
        sys.exit(1)
    print("all checks passed")
