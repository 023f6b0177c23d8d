"""Issue 16, partitioned datasets (docs/format.md, "Partitioned datasets"): a `.pvd`
series of `.pvtu` pieces converted by pvd2stm to a `.pstm` index over one `.stm` part
per piece, read by the STMReader plugin as one dataset, serially and under MPI.

The series: a waving sheet (64 x 48 points, 2961 quads, 20 steps) cut into 3 pieces
by columns of cells (the boundary columns of points shared), every piece with its
GlobalIds (vtkIdTypeArray), a time-varying float64 point array `height` and a
float32 cell array `pressure`, written with VTK's XML writers.

- pvd2stm `-o sheet.pstm --max-error-rel 1e-3 --array-error-rel 1e-3`: an index of 3
  parts (sheet/sheet_<k>.stm) with the counts of the pieces, written last;
- serial read of the index: the points merged by global id (3072, not the 3168 of
  the pieces), every coordinate within 1e-3 of the whole dataset's diagonal of the
  original at its global id at every step read, the cells (as global ids) those of
  the pieces in piece order, `height` and `pressure` within 1e-3 of their ranges,
  `stm_global_point_ids` not offered as a user array but given as the GlobalIds;
- `mpiexec -n 2` (3 parts >= 2 ranks: a contiguous run of parts each) and `-n 4`
  (3 parts < 4 ranks: part 0 split between ranks 0 and 1) `pvbatch --symmetric`:
  every rank's share is non-empty and the one the spec gives it; the union of the
  shares' cells is every cell once; each rank's points, cells and arrays equal the
  serial read at their global ids bit for bit; every point is owned (vtkGhostType 0)
  by exactly one rank; with a ghost level asked for, one warning says that ghost
  cells across parts are not provided;
- errors, each from a fresh pvpython: a missing part, a part with flipped bytes, a
  part whose counts disagree with its record, a truncated part, a bad first record, a
  newer index version, too few part records, an absolute path: an error naming the
  index, the part's path where there is one, and the reason; the output empty;
- a `.pvd` of `.vtu` to `-o x.pstm`: a one-part dataset without global ids, read
  equal to the `.stm` of the same series; a `.pvtu` series to `-o x.stm` keeps
  today's behaviour (the pieces appended, their points not merged, GlobalIds stored
  as an ordinary point array).
"""

import argparse
import glob
import json
import os
import shutil
import subprocess
import sys

import numpy as np

NX, NY, STEPS, PIECES = 64, 48, 20, 3
DUPLICATEPOINT = 1

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def clean_env():
    return {k: v for k, v in os.environ.items()
            if not k.startswith(("OMPI_", "PMIX_", "ORTE_", "OPAL_"))}


# ---------------------------------------------------------------------------- data
def sheet(t):
    """Points [NX*NY, 3] of the waving sheet at step t, and the quads [C, 4]."""
    x, y = np.meshgrid(np.linspace(0, 2, NX), np.linspace(0, 1.5, NY), indexing="xy")
    z = 0.2 * np.sin(2 * np.pi * x / 2 - 0.3 * t) * np.cos(1.3 * y + 0.1 * t)
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1).astype(np.float32)
    return pts


def quads():
    ids = np.arange(NX * NY).reshape(NY, NX)
    q = np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], axis=-1)
    return q  # [NY-1, NX-1, 4]


def piece_cells(k):
    """The quads of piece k: columns of cells [c0, c1)."""
    cols = np.array_split(np.arange(NX - 1), PIECES)[k]
    return quads()[:, cols[0]:cols[-1] + 1].reshape(-1, 4)


def make_series(folder, with_pieces=True):
    """The .pvd of .pvtu pieces (with_pieces) or of whole .vtu files."""
    from vtkmodules.util import numpy_support as ns
    from vtkmodules.vtkCommonCore import vtkPoints, vtkIdTypeArray
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkUnstructuredGrid
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter
    os.makedirs(folder, exist_ok=True)
    parts = [piece_cells(k) for k in range(PIECES)] if with_pieces else [quads().reshape(-1, 4)]
    entries = []
    for t in range(STEPS):
        pts = sheet(t)
        files = []
        for k, cells in enumerate(parts):
            used = np.unique(cells)
            local = np.full(NX * NY, -1, np.int64)
            local[used] = np.arange(used.size)
            g = vtkUnstructuredGrid()
            p = vtkPoints()
            p.SetData(ns.numpy_to_vtk(pts[used], deep=1))
            g.SetPoints(p)
            ca = vtkCellArray()
            off = ns.numpy_to_vtk(np.arange(0, 4 * len(cells) + 1, 4, dtype=np.int64), deep=1,
                                  array_type=16)  # VTK_ID_TYPE
            con = ns.numpy_to_vtk(local[cells].ravel().astype(np.int64), deep=1, array_type=16)
            ca.SetData(off, con)
            g.SetCells(9, ca)  # VTK_QUAD
            if with_pieces:
                gid = ns.numpy_to_vtk(used.astype(np.int64), deep=1, array_type=16)
                gid.SetName("GlobalIds")
                g.GetPointData().SetGlobalIds(gid)
            h = ns.numpy_to_vtk(height(pts, t)[used], deep=1)
            h.SetName("height")
            g.GetPointData().AddArray(h)
            pr = ns.numpy_to_vtk(pressure(pts, cells, t), deep=1)
            pr.SetName("pressure")
            g.GetCellData().AddArray(pr)
            name = "sheet_%d_%02d.vtu" % (k, t)
            w = vtkXMLUnstructuredGridWriter()
            w.SetInputData(g)
            w.SetFileName(os.path.join(folder, name))
            w.Write()
            files.append(name)
        if with_pieces:
            pname = "sheet_%02d.pvtu" % t
            with open(os.path.join(folder, pname), "w") as f:
                f.write('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" '
                        'version="0.1" byte_order="LittleEndian" header_type="UInt32">\n'
                        '<PUnstructuredGrid GhostLevel="0">\n'
                        '<PPointData GlobalIds="GlobalIds">\n'
                        '<PDataArray type="Int64" Name="GlobalIds" IdType="1"/>\n'
                        '<PDataArray type="Float64" Name="height"/>\n</PPointData>\n'
                        '<PCellData>\n<PDataArray type="Float32" Name="pressure"/>\n'
                        '</PCellData>\n<PPoints>\n<PDataArray type="Float32" '
                        'NumberOfComponents="3"/>\n</PPoints>\n')
                for n in files:
                    f.write('<Piece Source="%s"/>\n' % n)
                f.write('</PUnstructuredGrid>\n</VTKFile>\n')
            entries.append((t * 0.5, pname))
        else:
            entries.append((t * 0.5, files[0]))
    pvd = os.path.join(folder, "series.pvd")
    with open(pvd, "w") as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                '<Collection>\n')
        for t, n in entries:
            f.write('<DataSet timestep="%r" group="" part="0" file="%s"/>\n' % (t, n))
        f.write('</Collection>\n</VTKFile>\n')
    return pvd


def height(pts, t):
    return (pts[:, 2].astype(np.float64) + 0.01 * pts[:, 0] + 0.001 * t)


def pressure(pts, cells, t):
    c = pts[cells].astype(np.float64).mean(axis=1)
    return (np.sin(3 * c[:, 0] + 0.2 * t) * np.cos(2 * c[:, 1])).astype(np.float32)


# ------------------------------------------------------------------------ reading
def grid_arrays(d):
    """A vtkUnstructuredGrid as numpy: xyz, point gids, ghosts, cells (point gids,
    [C, 4]), cell gids, and the user's arrays."""
    from vtkmodules.util import numpy_support as ns
    out = {}
    n = d.GetNumberOfPoints()
    pd, cd = d.GetPointData(), d.GetCellData()
    out["xyz"] = ns.vtk_to_numpy(d.GetPoints().GetData()).astype(np.float64) if n else \
        np.zeros((0, 3))
    gids = pd.GetGlobalIds()
    out["pid"] = (ns.vtk_to_numpy(gids).astype(np.int64) if gids is not None else
                  np.arange(n, dtype=np.int64)) if n else np.zeros(0, np.int64)
    g = pd.GetArray("vtkGhostType")
    out["pghost"] = ns.vtk_to_numpy(g).astype(np.uint8) if g is not None and n else \
        np.zeros(n, np.uint8)
    nc = d.GetNumberOfCells()
    out["has_pghost"] = np.array([g is not None])
    cids = cd.GetGlobalIds()
    out["cid"] = (ns.vtk_to_numpy(cids).astype(np.int64) if cids is not None else
                  np.arange(nc, dtype=np.int64)) if nc else np.zeros(0, np.int64)
    cg = cd.GetArray("vtkGhostType")
    out["cghost"] = ns.vtk_to_numpy(cg).astype(np.uint8) if cg is not None and nc else \
        np.zeros(nc, np.uint8)
    if nc:
        conn = ns.vtk_to_numpy(d.GetCells().GetConnectivityArray()).astype(np.int64)
        out["cells"] = out["pid"][conn].reshape(-1, 4)
        out["types"] = ns.vtk_to_numpy(d.GetCellTypesArray()).astype(np.uint8)
    else:
        out["cells"] = np.zeros((0, 4), np.int64)
        out["types"] = np.zeros(0, np.uint8)
    for tag, attrs in (("pa_", pd), ("ca_", cd)):
        for i in range(attrs.GetNumberOfArrays()):
            a = attrs.GetArray(i)
            if a is not None and a.GetName() not in ("vtkGhostType", "GlobalPointIds",
                                                     "GlobalCellIds"):
                out[tag + a.GetName()] = ns.vtk_to_numpy(a).copy()
    return out


def rchar():
    try:
        with open("/proc/self/io") as f:
            for line in f:
                if line.startswith("rchar:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return -1


def dump(a):
    """One rank of `mpiexec pvbatch --symmetric`: its piece at two steps, saved."""
    from paraview.simple import LoadPlugin, OpenDataFile
    from vtkmodules.util.misc import calldata_type
    from vtkmodules.util.vtkConstants import VTK_STRING
    from vtkmodules.vtkCommonCore import vtkCommand
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkParallelCore import vtkMultiProcessController
    c = vtkMultiProcessController.GetGlobalController()
    rank, size = c.GetLocalProcessId(), c.GetNumberOfProcesses()
    LoadPlugin(a.plugin, remote=False)
    before = rchar()
    proxy = OpenDataFile(a.file)
    times = list(proxy.TimestepValues)
    out = {"times": np.array([times[0], times[len(times) // 2]])}
    alg = proxy.GetClientSideObject()
    warnings = []

    @calldata_type(VTK_STRING)
    def on_warning(obj, event, msg):
        warnings.append(msg)
    alg.AddObserver(vtkCommand.WarningEvent, on_warning)
    proxy.UpdatePipeline(times[0])  # ParaView's own request: this rank's piece
    for k, v in grid_arrays(proxy.GetClientSideObject().GetOutputDataObject(0)).items():
        out["pv_" + k] = v
    out["pv_warnings"] = np.array([len(warnings)])
    out["pv_warned_ghosts"] = np.array([sum("ghost cells across the boundaries of parts are "
                                            "not provided" in w for w in warnings)])
    out["pv_ghosts"] = np.array([alg.GetOutputInformation(0).Get(
        vtkStreamingDemandDrivenPipeline.UPDATE_NUMBER_OF_GHOST_LEVELS())])
    for i, t in enumerate(out["times"]):
        alg.UpdateTimeStep(t, rank, size, 0)
        d = alg.GetOutputDataObject(0)
        for k, v in grid_arrays(d).items():
            out["t%d_%s" % (i, k)] = v
        fd = d.GetFieldData()
        out["first_part"] = np.array([fd.GetArray("stm_first_part").GetValue(0)])
        out["parts_read"] = np.array([fd.GetArray("stm_parts_read").GetValue(0)])
    out["rchar"] = np.array([rchar() - before])
    n0 = len(warnings)
    alg.UpdateTimeStep(out["times"][1], rank, size, 1)  # the same request again: no warning
    out["ghost_warnings"] = np.array([len(warnings) - n0])
    out["ghost_points"] = np.array([alg.GetOutputDataObject(0).GetNumberOfPoints()])
    np.savez(a.prefix + "_rank%d.npz" % rank, **out)
    return 0


def open_child(a):
    """A fresh pvpython opening one (broken) file: prints its points after the update."""
    from paraview.simple import LoadPlugin, OpenDataFile
    LoadPlugin(a.plugin, remote=False)
    r = OpenDataFile(a.file)
    r.UpdatePipeline(0.0)
    d = r.GetClientSideObject().GetOutputDataObject(0)
    print("POINTS %d CELLS %d" % (d.GetNumberOfPoints(), d.GetNumberOfCells()), flush=True)
    return 0


def serial_read(path, times):
    """The serial read of `path` at `times` as grid_arrays dicts, and the array lists."""
    from paraview.simple import Delete, OpenDataFile
    r = OpenDataFile(path)
    res = []
    for t in times:
        r.UpdatePipeline(t)
        res.append(grid_arrays(r.GetClientSideObject().GetOutputDataObject(0)))
    names = (list(r.PointArrayStatus), list(r.CellArrayStatus))
    xml = r.GetXMLName()
    Delete(r)
    return res, names, xml


def expected_assignment(records, pieces):
    """stm_parts::Assign of the reader (docs/paraview.md): per rank (first, count, sub,
    subs)."""
    P = len(records)
    if P < pieces:
        out = []
        for r in range(pieces):
            p = r * P // pieces
            ranks = [q for q in range(pieces) if q * P // pieces == p]
            out.append((p, 1, r - ranks[0], len(ranks)))
        return out
    w = [c if c else n for n, c in records]
    cum = np.concatenate([[0], np.cumsum(w)]).astype(float)
    b = [0] * (pieces + 1)
    b[pieces] = P
    for r in range(1, pieces):
        target = cum[P] * r / pieces
        lo, hi = b[r - 1] + 1, P - (pieces - r)
        best = lo
        for k in range(lo, hi + 1):
            if abs(cum[k] - target) < abs(cum[best] - target):
                best = k
        b[r] = best
    return [(b[r], b[r + 1] - b[r], 0, 1) for r in range(pieces)]


def run_ranks(a, path, n, prefix):
    for f in glob.glob(prefix + "_rank*.npz"):
        os.remove(f)
    cmd = [a.mpiexec, "--oversubscribe", "-n", str(n)]
    if os.geteuid() == 0:
        cmd.insert(1, "--allow-run-as-root")
    cmd += [a.pvbatch, "--symmetric", os.path.abspath(__file__), "--dump", "--plugin",
            a.plugin, "--file", path, "--prefix", prefix]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=clean_env())
    check(res.returncode == 0, "%d ranks: mpiexec pvbatch succeeds %s" % (n, res.stderr[-800:]))
    return [dict(np.load(prefix + "_rank%d.npz" % r)) for r in range(n)
            if os.path.exists(prefix + "_rank%d.npz" % r)], res.stderr


def by_id(ids, values):
    order = np.argsort(ids)
    return ids[order], values[order]


def compare_ranks(a, path, records, serial, n, diag):
    prefix = os.path.join(a.tmp, "pstm_mpi%d" % n)
    ranks, stderr = run_ranks(a, path, n, prefix)
    check(len(ranks) == n, "%d ranks: every rank saved its piece" % n)
    if len(ranks) != n:
        return
    expect = expected_assignment(records, n)
    check(all((int(r["first_part"][0]), int(r["parts_read"][0])) == e[:2]
              for r, e in zip(ranks, expect)),
          "%d ranks: each rank reads the parts the spec gives it %s (read: %s)"
          % (n, [e[:2] for e in expect],
             [(int(r["first_part"][0]), int(r["parts_read"][0])) for r in ranks]))
    ser = serial[0]
    ser_xyz = {0: serial[0], 1: serial[1]}
    for i in (0, 1):
        s = ser_xyz[i]
        own_cells = [r["t%d_cid" % i][r["t%d_cghost" % i] == 0] for r in ranks]
        owned_cells = np.concatenate(own_cells)
        check(all(len(c) > 0 for c in own_cells),
              "%d ranks, step %d: every share is non-empty (%s cells, %s with ghosts)"
              % (n, i, [len(c) for c in own_cells], [len(r["t%d_cid" % i]) for r in ranks]))
        check(np.array_equal(np.sort(owned_cells), np.sort(s["cid"])),
              "%d ranks, step %d: the shares' cells are every cell once" % (n, i))
        ok_pts = ok_cells = ok_arr = True
        worst = [0.0]
        sid, sorder = np.sort(s["pid"]), np.argsort(s["pid"])
        for r in ranks:
            pid = r["t%d_pid" % i]
            pos = np.searchsorted(sid, pid)
            if pos.size and (pos.max() >= sid.size or not np.array_equal(sid[pos], pid)):
                ok_pts = False
                continue
            src = sorder[pos]
            # A point this rank owns is the serial read's copy, bit for bit; a copy of
            # another part (marked DUPLICATEPOINT) is that part's decoding of it, within
            # the bound of each (1e-3 of the diagonal) of the original.
            own = r["t%d_pghost" % i] == 0
            ok_pts &= np.array_equal(r["t%d_xyz" % i][own], s["xyz"][src][own])
            dev = np.abs(r["t%d_xyz" % i][~own] - s["xyz"][src][~own])
            worst[0] = max(worst[0], float(dev.max()) if dev.size else 0.0)
            cpos = np.searchsorted(s["cid"], r["t%d_cid" % i])
            ok_cells &= np.array_equal(r["t%d_cells" % i], s["cells"][cpos]) and \
                np.array_equal(r["t%d_types" % i], s["types"][cpos])
            for k in s:
                if k.startswith("pa_"):
                    mine = r.get("t%d_" % i + k)
                    ok_arr &= (mine is not None and mine.dtype == s[k].dtype and
                               np.array_equal(mine[own], s[k][src][own]))
                elif k.startswith("ca_"):
                    mine = r.get("t%d_" % i + k)
                    ok_arr &= (mine is not None and mine.dtype == s[k].dtype and
                               np.array_equal(mine, s[k][cpos]))
        check(ok_pts and worst[0] <= 2e-3 * diag,
              "%d ranks, step %d: every rank's owned points equal the serial read at their "
              "global ids, bit for bit; its copies of other parts' points within twice the "
              "bound (%.3g of %.3g)" % (n, i, worst[0], 2e-3 * diag))
        check(ok_cells, "%d ranks, step %d: every rank's cells (as global point ids) and types "
                        "equal the serial read's at their global cell ids" % (n, i))
        check(ok_arr, "%d ranks, step %d: every rank's point arrays (height, stm_group) at "
                      "its owned points and cell arrays (pressure) equal the serial read's, "
                      "bit for bit, dtype kept" % (n, i))
        owned = np.concatenate([r["t%d_pid" % i][r["t%d_pghost" % i] == 0] for r in ranks])
        check(np.array_equal(np.sort(owned), np.sort(s["pid"])),
              "%d ranks, step %d: every point is owned (vtkGhostType 0) by exactly one rank "
              "(%d owned of %d held)" % (n, i, owned.size,
                                         sum(r["t%d_pid" % i].size for r in ranks)))
        check(all(r["t%d_has_pghost" % i][0] for r in ranks),
              "%d ranks, step %d: every piece has a point vtkGhostType" % (n, i))
    # ParaView's own request gives each rank the same piece as UpdateTimeStep.
    check(all(np.array_equal(r["pv_cid"], r["t0_cid"]) for r in ranks),
          "%d ranks: ParaView's piece request gives each rank the same share" % n)
    # Balance: parts whole (P >= R) as the spec assigns them; a split part's sub-pieces
    # within 10 % of each other.
    for first in sorted({e[0] for e in expect if e[3] > 1}):
        sizes = [int((r["t0_cghost"] == 0).sum()) for r, e in zip(ranks, expect) if e[0] == first]
        check(max(sizes) <= 1.1 * min(sizes),
              "%d ranks: part %d split among %d ranks, shares within 10 %% (%s cells)"
              % (n, first, len(sizes), sizes))
    check(all(int(r["pv_ghosts"][0]) == 1 and int(r["pv_warnings"][0]) == 1 and
              int(r["pv_warned_ghosts"][0]) == 1 for r in ranks),
          "%d ranks: ParaView's request asks for a ghost level (%s) and gets one warning "
          "saying that ghost cells across parts are not provided (%s)"
          % (n, [int(r["pv_ghosts"][0]) for r in ranks],
             [int(r["pv_warned_ghosts"][0]) for r in ranks]))
    check(all(int(r["ghost_warnings"][0]) == 0 for r in ranks),
          "%d ranks: the same piece request at another time step is not warned about again "
          "(%s)" % (n, [int(r["ghost_warnings"][0]) for r in ranks]))
    print("%d ranks: bytes read per rank (rchar, open + 3 updates): %s; parts of %s bytes"
          % (n, [int(r["rchar"][0]) for r in ranks],
             [os.path.getsize(p) for p in sorted(glob.glob(os.path.join(
                 os.path.dirname(path), "sheet", "sheet_*.stm")))]))


def run_open(a, path):
    res = subprocess.run([a.pvpython, os.path.abspath(__file__), "--open", "--plugin", a.plugin,
                          "--file", path], capture_output=True, text=True, timeout=120,
                         env=clean_env())
    return res.returncode, res.stdout + res.stderr


def other_part(a, src_folder, base, name, time_scale, extra):
    """Piece 1 of the series alone (its .vtu files) at times scaled by `time_scale`,
    converted with `extra` options to base/NAME.pstm: a part NAME/NAME_0.stm with piece
    1's counts, to put in an index beside the good parts."""
    pvd = os.path.join(src_folder, name + ".pvd")
    with open(pvd, "w") as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                '<Collection>\n')
        for t in range(STEPS):
            f.write('<DataSet timestep="%r" group="" part="0" file="sheet_1_%02d.vtu"/>\n'
                    % (t * 0.5 * time_scale, t))
        f.write('</Collection>\n</VTKFile>\n')
    res = subprocess.run([a.pvpython, os.path.join(a.scripts, "pvd2stm.py"), pvd,
                          os.path.join(base, name + ".pstm"), "--max-error-rel", "1e-3",
                          "--pystm", a.pystm] + extra, capture_output=True, text=True,
                         timeout=600, env=clean_env())
    check(res.returncode == 0, "%s: piece 1 alone converted %s" % (name, res.stderr[-300:]))
    return "%s/%s_0.stm" % (name, name)


def error_cases(a, index, records):
    base = os.path.join(a.tmp, "pstm_err")
    shutil.rmtree(base, ignore_errors=True)
    shutil.copytree(os.path.dirname(index), base, ignore=shutil.ignore_patterns("*.vtu", "*.pvtu",
                                                                                "*.pvd"))
    good = open(os.path.join(base, "sheet.pstm")).read()
    part1 = os.path.join(base, "sheet", "sheet_1.stm")
    # Bytes flipped in the header of part 1; part 2 cut to 300 bytes.
    bad1 = os.path.join(base, "sheet", "bad_1.stm")
    data = bytearray(open(part1, "rb").read())
    for i in range(8, 40):
        data[i] ^= 0x5A
    open(bad1, "wb").write(bytes(data))
    cut2 = os.path.join(base, "sheet", "cut_2.stm")
    open(cut2, "wb").write(open(os.path.join(base, "sheet", "sheet_2.stm"), "rb").read()[:300])
    n1 = records[1][0]
    shifted = other_part(a, os.path.dirname(index), base, "shift", 2.0, [])
    noheight = other_part(a, os.path.dirname(index), base, "noheight", 1.0,
                          ["--drop-arrays", "height"])
    cases = [
        ("other times", good.replace("sheet/sheet_1.stm", shifted),
         [shifted, "frame 1 is at time 1 where part 0 has 0.5"]),
        ("other arrays", good.replace("sheet/sheet_1.stm", noheight),
         [noheight, "does not have the arrays of part 0"]),
        ("missing part", good.replace("sheet/sheet_1.stm", "sheet/gone_1.stm"),
         ["sheet/gone_1.stm", "missing"]),
        ("corrupt part", good.replace("sheet/sheet_1.stm", "sheet/bad_1.stm"),
         ["sheet/bad_1.stm", "does not open", "corrupt"]),
        ("truncated part", good.replace("sheet/sheet_2.stm", "sheet/cut_2.stm"),
         ["sheet/cut_2.stm", "does not open"]),
        ("counts disagree", good.replace("part %d " % n1, "part %d " % (n1 + 1), 1)
         if good.count("part %d " % n1) else good,
         ["sheet/sheet_1.stm" if records[0][0] != n1 else "sheet/sheet_0.stm",
          "where the index records"]),
        ("bad first record", good.replace("pstm 1", "pstx 1"), ["first record must be"]),
        ("newer version", good.replace("pstm 1", "pstm 2"), ["version 2 is not supported"]),
        ("too few parts", good.replace("parts 3", "parts 4"), ["\"parts 4\" but 3 part records"]),
        ("too many parts", good.replace("parts 3", "parts 2"), ["more part records than the 2"]),
        ("absolute path", good.replace("sheet/sheet_2.stm", os.path.join(base, "sheet",
                                                                         "sheet_2.stm")),
         ["absolute path", "relative to the directory of the index"]),
    ]
    for what, text, needles in cases:
        path = os.path.join(base, "case_%s.pstm" % what.replace(" ", "_"))
        with open(path, "w") as f:
            f.write(text)
        rc, out = run_open(a, path)
        named = os.path.basename(path) in out
        found = all(nd in out for nd in needles)
        empty = "POINTS 0 CELLS 0" in out or "POINTS" not in out
        crashed = rc < 0 or "Segmentation" in out
        msg = [l for l in out.splitlines() if "Cannot read" in l][:1]
        check(named and found and empty and not crashed,
              "%s: an error naming the index%s and the reason, the output empty, no crash: %s"
              % (what, " and the part" if "part" in " ".join(needles) else "",
                 msg[0].strip() if msg else out[-600:]))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--pvbatch")
    p.add_argument("--pvpython")
    p.add_argument("--mpiexec")
    p.add_argument("--scripts")
    p.add_argument("--pystm")
    p.add_argument("--tmp")
    p.add_argument("--dump", action="store_true")
    p.add_argument("--open", action="store_true")
    p.add_argument("--file")
    p.add_argument("--prefix")
    a = p.parse_args()
    if a.dump:
        return dump(a)
    if a.open:
        return open_child(a)
    if not glob.glob(os.path.join(a.pystm, "lib", "python3*", "site-packages", "pystm*")):
        print("no pystm in %s (scripts/python_setup.sh): skipped" % a.pystm)
        return 77
    from paraview.simple import LoadPlugin
    LoadPlugin(a.plugin, remote=False)
    folder = os.path.join(a.tmp, "pstm")
    shutil.rmtree(folder, ignore_errors=True)
    pvd = make_series(folder)
    index = os.path.join(folder, "sheet.pstm")
    pvd2stm = os.path.join(a.scripts, "pvd2stm.py")
    res = subprocess.run([a.pvpython, pvd2stm, pvd, index, "--max-error-rel", "1e-3",
                          "--array-error-rel", "1e-3", "--pystm", a.pystm, "--json"],
                         capture_output=True, text=True, timeout=600, env=clean_env())
    check(res.returncode == 0, "pvd2stm .pvd of .pvtu -> .pstm succeeds %s" % res.stderr[-600:])
    if res.returncode != 0:
        return 1
    rep = json.loads(res.stdout)
    lines = [l for l in open(index).read().splitlines() if l and not l.startswith("#")]
    records = [(int(l.split()[1]), int(l.split()[2])) for l in lines[2:]]
    piece_counts = [(np.unique(piece_cells(k)).size, len(piece_cells(k))) for k in range(PIECES)]
    check(lines[:2] == ["pstm 1", "parts 3"] and records == piece_counts and
          [l.split(" ", 3)[3] for l in lines[2:]] == ["sheet/sheet_%d.stm" % k for k in range(3)],
          "the index: pstm 1, 3 parts, the pieces' counts %s, sheet/sheet_<k>.stm" % records)
    check(not os.path.exists(index + ".partial"), "no temporary index left")
    check(rep["global_point_ids"] and rep["output_bytes"] == os.path.getsize(index) + sum(
        os.path.getsize(os.path.join(folder, r["path"])) for r in rep["parts"]),
        "the report counts the parts and the index (%d bytes), with global ids"
        % rep["output_bytes"])
    diag = float(np.linalg.norm(np.ptp(np.concatenate([sheet(t) for t in range(STEPS)]).astype(
        np.float64), axis=0)))
    check(all(abs(r["reference_extent"] - diag) <= 1e-9 * diag for r in rep["parts"]),
          "every part encoded with the whole dataset's diagonal %.6g as reference extent" % diag)
    hr = [x["reference_range"] for r in rep["parts"] for x in r["arrays"] if x["name"] == "height"]
    allh = np.concatenate([height(sheet(t), t) for t in range(STEPS)])
    check(len(hr) == 3 and all(abs(x - np.ptp(allh)) <= 1e-12 * np.ptp(allh) for x in hr),
          "height's reference range is its range over every part (%s)" % hr)

    # Serial read: merged by global id, within the bounds.
    picks = [0.0, 0.5 * (STEPS // 2)]
    serial, names, xml = serial_read(index, picks)
    check(xml == "STMReader", "OpenDataFile picks STMReader for .pstm")
    check(names == (["height"], ["pressure"]),
          "PointArrayStatus / CellArrayStatus list height / pressure, not "
          "stm_global_point_ids (%s)" % (names,))
    s0 = serial[0]
    check(np.array_equal(s0["pid"], np.arange(NX * NY)),
          "serial: %d points merged by global id, in increasing id" % s0["pid"].size)
    cells = np.concatenate([piece_cells(k) for k in range(PIECES)])
    check(all(np.array_equal(s["cells"], cells) for s in serial) and
          np.array_equal(s0["cid"], np.arange(len(cells))),
          "serial: the cells are the pieces' in piece order (%d)" % len(cells))
    for s, step in zip(serial, (0, STEPS // 2)):
        pts = sheet(step).astype(np.float64)
        err = np.abs(s["xyz"] - pts[s["pid"]]).max()
        check(err <= 1e-3 * diag * (1 + 1e-6),
              "serial, step %d: every coordinate within 1e-3 of the diagonal (%.3g of %.3g)"
              % (step, err, 1e-3 * diag))
        h = height(sheet(step), step)[s["pid"]]
        eh = np.abs(s["pa_height"] - h).max()
        pr = pressure(sheet(step), cells, step).astype(np.float64)
        allp = np.concatenate([pressure(sheet(t), cells, t) for t in range(STEPS)])
        ep = np.abs(s["ca_pressure"].astype(np.float64) - pr).max()
        check(eh <= 1e-3 * np.ptp(allh) * (1 + 1e-6) and
              ep <= 1e-3 * float(np.ptp(allp)) * (1 + 1e-6),
              "serial, step %d: height within 1e-3 of its range (%.3g), pressure too (%.3g)"
              % (step, eh / np.ptp(allh), ep / float(np.ptp(allp))))
        check(s["pa_height"].dtype == np.float64 and s["ca_pressure"].dtype == np.float32,
              "serial: dtypes kept (float64, float32)")
        check(not s["has_pghost"][0], "serial: no vtkGhostType")

    # Under MPI: 2 ranks (3 parts >= 2 ranks) and 4 ranks (3 parts < 4 ranks).
    for n in (2, 4):
        compare_ranks(a, index, records, serial, n, diag)

    error_cases(a, index, records)

    # A .pvd of .vtu as a one-part .pstm (no global ids: concatenation), equal to the
    # .stm of the same series; a .pvtu series to .stm as before this change.
    whole = make_series(os.path.join(a.tmp, "pstm_whole"), with_pieces=False)
    one = os.path.join(a.tmp, "pstm_whole", "one.pstm")
    single = os.path.join(a.tmp, "pstm_whole", "one.stm")
    ok = all(subprocess.run([a.pvpython, pvd2stm, whole, out, "--max-error-rel", "1e-3",
                             "--pystm", a.pystm], capture_output=True, text=True,
                            timeout=600, env=clean_env()).returncode == 0
             for out in (one, single))
    check(ok, "pvd2stm .pvd of .vtu -> .pstm and -> .stm succeed")
    if ok:
        text = open(one).read()
        check("parts 1\n" in text and "one/one_0.stm" in text, "one part: one/one_0.stm")
        ra, _, _ = serial_read(one, [0.5])
        rb, _, _ = serial_read(single, [0.5])
        check(np.array_equal(ra[0]["xyz"], rb[0]["xyz"]) and
              np.array_equal(ra[0]["cells"], rb[0]["cells"]),
              "the one-part .pstm reads as the .stm of the same series")
    legacy = os.path.join(folder, "legacy.stm")
    res = subprocess.run([a.pvpython, pvd2stm, pvd, legacy, "--max-error-rel", "1e-3",
                          "--pystm", a.pystm, "--json"], capture_output=True, text=True,
                         timeout=600, env=clean_env())
    if res.returncode == 0:
        r = json.loads(res.stdout)
        check(r["vertices"] == sum(c[0] for c in piece_counts) and
              any(x["name"] == "GlobalIds" for x in r["arrays"]),
              "a .pvtu series to .stm: the pieces appended (%d points), GlobalIds an ordinary "
              "array, as before" % r["vertices"])
    else:
        check(False, "a .pvtu series to .stm succeeds %s" % res.stderr[-400:])

    # pvd2stm refuses a series whose steps have different piece counts, naming the step.
    two = open(os.path.join(folder, "sheet_01.pvtu")).read()
    two = two.replace('<Piece Source="sheet_2_01.vtu"/>\n', "")
    with open(os.path.join(folder, "two_01.pvtu"), "w") as f:
        f.write(two)
    bad = os.path.join(folder, "uneven.pvd")
    with open(bad, "w") as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                '<Collection>\n<DataSet timestep="0" file="sheet_00.pvtu"/>\n'
                '<DataSet timestep="0.5" file="two_01.pvtu"/>\n</Collection>\n</VTKFile>\n')
    res = subprocess.run([a.pvpython, pvd2stm, bad, os.path.join(folder, "uneven.pstm"),
                          "--pystm", a.pystm], capture_output=True, text=True, timeout=600,
                         env=clean_env())
    check(res.returncode == 1 and "time 0.5 (two_01.pvtu) has 2 pieces where time 0 has 3"
          in res.stderr and not os.path.exists(os.path.join(folder, "uneven.pstm")),
          "pvd2stm: steps with different piece counts are refused, naming the step, no "
          "index: %s" % res.stderr.strip()[-300:])

    print("%d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    if "--dump" in sys.argv:
        main()  # under pvbatch: sys.exit would leave MPI without finalizing
    else:
        sys.exit(main())
