"""Issue 16: the reader under MPI.  `mpiexec -n N pvbatch --symmetric` runs this file
with --dump on every rank: each rank reads its piece (UPDATE_PIECE_NUMBER = rank of
UPDATE_NUMBER_OF_PIECES = N, with and without a ghost level) at two time steps and
saves it.  The driver (pvpython, no --dump) then checks the pieces against the serial
read of the same file:

- every rank's own cells (not ghosts) are non-empty, disjoint, balanced within 10 %,
  and together every cell;
- each piece's points, cell types and cells, mapped through GlobalPointIds and
  GlobalCellIds, equal the serial read point for point (bit for bit) at both times;
- every point is owned (vtkGhostType 0) by exactly one rank, and the owned points of
  all ranks are every point;
- with one ghost level, the ghost cells are exactly the cells outside the share that
  share a point with it, marked DUPLICATECELL.

- every piece carries its share of every array of the file (issue 15): each point
  array's tuples equal the serial read's at the piece's global point ids, each cell
  array's at its global cell ids (ghosts included), bit for bit, dtype kept, and
  every array of the serial read is on every rank.

Run on a synthetic hexahedral bar with point and cell arrays of eight dtypes, on
samba (triangles, no arrays) and on the beam (hexahedra with the point arrays
U, VELO, S, E, RF, ERROR, written by the plugin's writer from the .pvd) when the shared
data is there.

The writer under MPI (--save: `mpiexec -n N pvbatch`, the script on rank 0 calls
SaveData): every rank's piece is gathered to rank 0, which writes one file; read back,
it equals the serial SaveData's file frame for frame, arrays included.  The beam's
.pvd is written with its arrays under 2 ranks too, equal to the serial write, and
without them with DropArrays.
"""

import argparse
import glob
import os
import subprocess
import sys

import numpy as np

DUPLICATECELL = 1   # vtkDataSetAttributes::DUPLICATECELL
DUPLICATEPOINT = 1  # vtkDataSetAttributes::DUPLICATEPOINT


def arrays_of(data, times_index, out):
    """The piece `data` as numpy arrays, keyed with the time index."""
    from vtkmodules.util import numpy_support as ns
    pd, cd = data.GetPointData(), data.GetCellData()
    k = "t%d_" % times_index
    if data.GetNumberOfPoints() == 0:
        out[k + "xyz"] = np.zeros((0, 3))
        out[k + "pid"] = np.zeros(0, np.int64)
        out[k + "pghost"] = np.zeros(0, np.uint8)
    else:
        out[k + "xyz"] = ns.vtk_to_numpy(data.GetPoints().GetData()).astype(np.float64)
        out[k + "pid"] = ns.vtk_to_numpy(pd.GetGlobalIds()).astype(np.int64)
        out[k + "pghost"] = ns.vtk_to_numpy(pd.GetArray("vtkGhostType")).astype(np.uint8)
    n = data.GetNumberOfCells()
    out[k + "cid"] = (ns.vtk_to_numpy(cd.GetGlobalIds()).astype(np.int64) if n
                      else np.zeros(0, np.int64))
    g = cd.GetArray("vtkGhostType")
    out[k + "cghost"] = (ns.vtk_to_numpy(g).astype(np.uint8) if g is not None
                         else np.zeros(n, np.uint8))
    out[k + "types"] = (ns.vtk_to_numpy(data.GetCellTypesArray()).astype(np.uint8) if n
                        else np.zeros(0, np.uint8))
    cells = data.GetCells()
    out[k + "offsets"] = (ns.vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64) if n
                          else np.zeros(1, np.int64))
    out[k + "conn"] = (ns.vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64) if n
                       else np.zeros(0, np.int64))
    for tag, attrs in (("pa_", pd), ("ca_", cd)):
        for name, values in data_arrays(attrs).items():
            out[k + tag + name] = values


STRUCTURE = ("vtkGhostType", "GlobalPointIds", "GlobalCellIds")


def serial_arrays(proxy, t):
    """Point and cell arrays of a proxy's output at time t, keyed by name."""
    proxy.UpdatePipeline(t)
    d = proxy.GetClientSideObject().GetOutputDataObject(0)
    res = data_arrays(d.GetPointData())
    res.update(data_arrays(d.GetCellData()))
    res.pop("stm_group", None)
    return res


def data_arrays(attrs):
    """The arrays of a vtkPointData / vtkCellData as numpy, without the piece structure."""
    from vtkmodules.util import numpy_support as ns
    res = {}
    for i in range(attrs.GetNumberOfArrays()):
        a = attrs.GetArray(i)
        if a is not None and a.GetName() not in STRUCTURE:
            res[a.GetName()] = ns.vtk_to_numpy(a).copy()
    return res


def dump(a):
    from paraview.simple import LoadPlugin, OpenDataFile
    from vtkmodules.vtkParallelCore import vtkMultiProcessController
    c = vtkMultiProcessController.GetGlobalController()
    rank, size = c.GetLocalProcessId(), c.GetNumberOfProcesses()
    LoadPlugin(a.plugin, remote=False)
    proxy = OpenDataFile(a.file)
    times = list(proxy.TimestepValues)
    picks = [times[0], times[len(times) // 2]]
    out = {"times": np.array(picks)}
    # Through ParaView's own pipeline (the piece is the rank's)...
    proxy.UpdatePipeline(picks[0])
    arrays_of(proxy.GetClientSideObject().GetOutputDataObject(0), 9, out)
    # ...and through the VTK algorithm, with the ghost levels of the test.
    alg = proxy.GetClientSideObject()
    for i, t in enumerate(picks):
        alg.UpdateTimeStep(t, rank, size, a.ghosts)
        arrays_of(alg.GetOutputDataObject(0), i, out)
    np.savez(a.prefix + "_rank%d.npz" % rank, **out)
    return 0


def save(a):
    from paraview.simple import LoadPlugin, OpenDataFile, SaveData
    LoadPlugin(a.plugin, remote=False)
    proxy = OpenDataFile(a.file)
    props = dict(kv.split("=", 1) for kv in a.props.split(";") if kv) if a.props else {}
    props = {k: (float(v) if k == "ArrayErrorRel" else int(v) if k == "ArrayRangeOfAllSteps"
                 else v) for k, v in props.items()}
    SaveData(a.out, proxy=proxy, DropArrays=1 if a.drop else 0, **props)
    return 0


def serial(a, path, times, with_arrays=False):
    """The serial read at `times`: points [F, V, 3] float64, types, offsets, conn."""
    from paraview.simple import OpenDataFile, Delete
    from vtkmodules.util import numpy_support as ns
    r = OpenDataFile(path)
    pts, arrays = [], []
    for t in times:
        r.UpdatePipeline(t)
        d = r.GetClientSideObject().GetOutputDataObject(0)
        pts.append(ns.vtk_to_numpy(d.GetPoints().GetData()).astype(np.float64))
        arrays.append((data_arrays(d.GetPointData()), data_arrays(d.GetCellData())))
    cells = d.GetCells()
    res = (np.stack(pts), ns.vtk_to_numpy(d.GetCellTypesArray()).astype(np.uint8),
           ns.vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64),
           ns.vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64))
    Delete(r)
    return res if not with_arrays else res + (arrays,)


failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def run_ranks(a, path, n, ghosts, prefix):
    for f in glob.glob(prefix + "_rank*.npz"):
        os.remove(f)
    cmd = [a.mpiexec, "--oversubscribe", "-n", str(n)]
    if os.geteuid() == 0:
        cmd.insert(1, "--allow-run-as-root")
    cmd += [a.pvbatch, "--symmetric", os.path.abspath(__file__), "--dump", "--plugin",
            a.plugin, "--file", path, "--ghosts", str(ghosts), "--prefix", prefix]
    # pvpython is an MPI singleton: its OMPI/PMIx variables would make the child
    # mpiexec think it runs inside a job.
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=clean_env())
    check(res.returncode == 0, "%s, %d ranks, %d ghost levels: mpiexec pvbatch succeeds %s"
          % (os.path.basename(path), n, ghosts, res.stderr[-600:]))
    return [dict(np.load(prefix + "_rank%d.npz" % r)) for r in range(n)
            if os.path.exists(prefix + "_rank%d.npz" % r)]


def clean_env():
    return {k: v for k, v in os.environ.items()
            if not k.startswith(("OMPI_", "PMIX_", "ORTE_", "OPAL_"))}


def run_save(a, path, n, out, drop=False, props=""):
    """SaveData of `path` to `out` with n ranks (n = 1: plain pvbatch)."""
    if os.path.exists(out):
        os.remove(out)
    cmd = [a.pvbatch, os.path.abspath(__file__), "--save", "--plugin", a.plugin,
           "--file", path, "--out", out] + (["--drop"] if drop else []) + \
          (["--props", props] if props else [])
    if n > 1:
        cmd = [a.mpiexec, "--oversubscribe", "-n", str(n)] + cmd
        if os.geteuid() == 0:
            cmd.insert(1, "--allow-run-as-root")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=clean_env())


def compare_writes(a, path, drop=False):
    name = os.path.basename(path)
    ser = os.path.join(a.tmp, "write_serial.stm")
    res = run_save(a, path, 1, ser, drop)
    check(os.path.exists(ser), "%s: serial SaveData writes %s" % (name, res.stderr[-300:]))
    for n in (2, 4):
        par = os.path.join(a.tmp, "write_%d.stm" % n)
        res = run_save(a, path, n, par, drop)
        check(os.path.exists(par), "%s: SaveData with %d ranks writes one file %s"
              % (name, n, res.stderr[-300:]))
        if not (os.path.exists(par) and os.path.exists(ser)):
            continue
        times = [0.0]
        from paraview.simple import OpenDataFile, Delete
        r = OpenDataFile(par)
        times = list(r.TimestepValues)
        Delete(r)
        got = serial(a, par, times, with_arrays=True)
        want = serial(a, ser, times, with_arrays=True)
        same_arrays = all(sorted(g[i]) == sorted(w[i]) and
                          all(g[i][k].dtype == w[i][k].dtype and
                              np.array_equal(g[i][k], w[i][k]) for k in w[i])
                          for g, w in zip(got[4], want[4]) for i in (0, 1))
        names = sorted(want[4][0][0]) + sorted(want[4][0][1])
        check(all(np.array_equal(x, y) for x, y in zip(got[:4], want[:4])) and same_arrays,
              "%s: the file written with %d ranks reads back equal to the serial write "
              "(%d frames, every point, cells, arrays %s)" % (name, n, len(times), names))
        with open(par, "rb") as f1, open(ser, "rb") as f2:
            print("     (%d ranks: the files are %s)"
                  % (n, "byte-identical" if f1.read() == f2.read() else "not byte-identical"))


def compare(a, path, n, ghosts):
    what = "%s, %d ranks, %d ghost levels" % (os.path.basename(path), n, ghosts)
    ranks = run_ranks(a, path, n, ghosts, os.path.join(a.tmp, "pieces"))
    if len(ranks) != n:
        check(False, "%s: every rank saved its piece (%d of %d)" % (what, len(ranks), n))
        return
    times = ranks[0]["times"]
    xyz, types, offsets, conn, arrays = serial(a, path, times, with_arrays=True)
    num_cells, num_points = len(types), xyz.shape[1]
    cell_points = [conn[offsets[c]:offsets[c + 1]] for c in range(num_cells)]
    # Cells by point, for the ghost check.
    by_point = [[] for _ in range(num_points)]
    for c, pts in enumerate(cell_points):
        for p in pts:
            by_point[p].append(c)
    own_counts = []
    owned_cells = np.zeros(num_cells, np.int64)
    owned_points = np.zeros(num_points, np.int64)
    for r, d in enumerate(ranks):
        for i in (0, 1, 9):
            k = "t%d_" % i
            if i == 9 and ghosts:
                continue  # ParaView's own request asks no ghost level
            ti = 0 if i == 9 else i
            cid, pid, cg = d[k + "cid"], d[k + "pid"], d[k + "cghost"]
            own = cid[cg == 0]
            if i == 0:
                own_counts.append(len(own))
                owned_cells[own] += 1
                owned_points[pid[d[k + "pghost"] == 0]] += 1
            same = (np.array_equal(d[k + "xyz"], xyz[ti][pid])
                    and np.array_equal(d[k + "types"], types[cid]))
            local_conn_ok = all(np.array_equal(pid[d[k + "conn"][d[k + "offsets"][j]:
                                                              d[k + "offsets"][j + 1]]],
                                               cell_points[c]) for j, c in enumerate(cid))
            check(same and local_conn_ok,
                  "%s: rank %d at time %g%s: points, types and cells equal the serial read "
                  "through the global ids" % (what, r, times[ti],
                                               " (ParaView's request)" if i == 9 else ""))
            bad = []
            for tag, ids, whole in (("pa_", pid, arrays[ti][0]), ("ca_", cid, arrays[ti][1])):
                mine = {key[len(k + tag):]: d[key] for key in d if key.startswith(k + tag)}
                if sorted(mine) != sorted(whole):
                    bad.append("%s names %s != %s" % (tag, sorted(mine), sorted(whole)))
                    continue
                for name, values in whole.items():
                    if mine[name].dtype != values.dtype or \
                            not np.array_equal(mine[name], values[ids]):
                        bad.append(tag + name)
            check(not bad, "%s: rank %d at time %g%s: its share of every array (%d point, %d "
                  "cell) equals the serial read's at its global ids %s"
                  % (what, r, times[ti], " (ParaView's request)" if i == 9 else "",
                     len(arrays[ti][0]), len(arrays[ti][1]), bad[:3]))
            if i == 0 and ghosts:
                want = set()
                own_set = set(own.tolist())
                for c in own:
                    for p in cell_points[c]:
                        want.update(x for x in by_point[p] if x not in own_set)
                got = set(cid[cg == DUPLICATECELL].tolist())
                check(got == want and not (set(cid[cg == 0].tolist()) & got),
                      "%s: rank %d's ghost cells are the cells that share a point with its "
                      "share (%d, %d expected)" % (what, r, len(got), len(want)))
    check(min(own_counts) > 0, "%s: every rank's share is non-empty (%s)" % (what, own_counts))
    check(max(own_counts) <= 1.1 * min(own_counts),
          "%s: shares balanced within 10 %% (%s)" % (what, own_counts))
    check(np.all(owned_cells == 1), "%s: every cell is in exactly one share" % what)
    used = np.zeros(num_points, bool)
    used[conn] = True
    check(np.all(owned_points[used] == 1) and np.all(owned_points[~used] == 0),
          "%s: every point is owned by exactly one rank" % what)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--dump", action="store_true")
    p.add_argument("--save", action="store_true")
    p.add_argument("--out")
    p.add_argument("--drop", action="store_true")
    p.add_argument("--props", default="", help="writer properties, NAME=VALUE;...")
    p.add_argument("--plugin", required=True)
    p.add_argument("--file")
    p.add_argument("--ghosts", type=int, default=0)
    p.add_argument("--prefix")
    p.add_argument("--pvbatch")
    p.add_argument("--mpiexec")
    p.add_argument("--pvpython")
    p.add_argument("--tmp")
    p.add_argument("--data")
    p.add_argument("--stm", help="the stm tool")
    p.add_argument("--pystm", help="virtual environment of pystm (for the beam)")
    a = p.parse_args()
    if a.dump:
        return dump(a)
    if a.save:
        return save(a)
    from paraview.simple import LoadPlugin
    LoadPlugin(a.plugin, remote=False)
    os.makedirs(a.tmp, exist_ok=True)
    files = []
    samba = os.path.join(a.data, "samba", "samba")
    if os.path.isfile(samba + ".pc2"):
        out = os.path.join(a.tmp, "pieces_samba.stm")
        subprocess.run([a.stm, "encode", "--mesh", samba + ".obj", samba + ".pc2", "-o", out],
                       check=True, capture_output=True)
        files.append(out)
    beam = os.path.join(a.data, "fields", "beam", "beam.pvd")
    if os.path.isfile(beam):
        # The beam with its arrays, written by the plugin's writer (serial pvbatch).
        out = os.path.join(a.tmp, "pieces_beam.stm")
        res = run_save(a, beam, 1, out)
        check(os.path.exists(out), "beam: SaveData writes it with its arrays %s"
              % res.stderr[-300:])
        if os.path.exists(out):
            files.append(out)
    # A synthetic bar with point and cell arrays of several dtypes (test_pvbatch_fields'
    # series), written by the plugin: cell arrays in pieces and through the gather.
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from test_pvbatch_fields import make_series
    bar_pvd = make_series(os.path.join(a.tmp, "pieces_bar"))
    bar = os.path.join(a.tmp, "pieces_bar.stm")
    res = run_save(a, bar_pvd, 1, bar)
    check(os.path.exists(bar), "bar: SaveData writes it with its arrays %s" % res.stderr[-300:])
    if os.path.exists(bar):
        files.append(bar)
        # Bounds relative to the whole series' range (the writer's first pass runs on
        # the gathered steps): the same file with 1 and 2 ranks, every bound honoured.
        props = "ArrayErrorRel=1e-3;ArrayRangeOfAllSteps=1"
        b1, b2 = (os.path.join(a.tmp, "bar_range_%d.stm" % n) for n in (1, 2))
        r1, r2 = run_save(a, bar_pvd, 1, b1, props=props), run_save(a, bar_pvd, 2, b2, props=props)
        same = os.path.exists(b1) and os.path.exists(b2) and \
            open(b1, "rb").read() == open(b2, "rb").read()
        check(same, "bar with ArrayRangeOfAllSteps: 2 ranks write the serial file byte for "
              "byte %s" % (r1.stderr + r2.stderr)[-300:])
        if os.path.exists(b2):
            from paraview.simple import OpenDataFile, PVDReader, Delete
            src, got = PVDReader(FileName=bar_pvd), OpenDataFile(b2)
            times = list(src.TimestepValues)
            want = [serial_arrays(src, t) for t in times]
            rng = {k: float(max(np.nanmax(w[k]) for w in want) - min(np.nanmin(w[k]) for w in want))
                   for k in want[0] if want[0][k].dtype.kind == "f"}
            over = []
            for t, w in zip(times, want):
                g = serial_arrays(got, t)
                for k, v in w.items():
                    lim = 1e-3 * rng[k] * (1 + 1e-12) if k in rng else 0.0
                    if np.max(np.abs(g[k].astype(np.float64) - v.astype(np.float64))) > lim:
                        over.append((t, k))
            check(not over, "bar with ArrayRangeOfAllSteps, 2 ranks: every float value within "
                  "1e-3 of its range over all steps, integers exact %s" % over[:3])
            got.UpdatePipeline(times[0])
            fd = got.GetClientSideObject().GetOutputDataObject(0).GetFieldData()
            recorded = {k: fd.GetArray("STM_%s_%s_bound" % ("cell" if k in ("S", "mat", "cnt")
                                                            else "point", k)).GetValue(0)
                        for k in rng}
            check(all(abs(recorded[k] - 1e-3 * rng[k]) <= 1e-9 * rng[k] for k in rng),
                  "bar with ArrayRangeOfAllSteps: each float array's recorded bound is 1e-3 of "
                  "its range over all steps (U's is 0 at step 0) %s"
                  % {k: "%.4g/%.4g" % (recorded[k], 1e-3 * rng[k]) for k in rng})
            Delete(got)
            Delete(src)
    if not files:
        print("skipped: no shared data")
        return 77
    for path in files:
        for n in (2, 4):
            for ghosts in (0, 1):
                compare(a, path, n, ghosts)
        compare_writes(a, path)
    if os.path.isfile(beam):
        # The .pvd itself (no global ids: the PVD reader gives rank 0 the whole mesh)
        # under 2 ranks: its arrays are stored, as in serial; DropArrays leaves them out.
        ser = os.path.join(a.tmp, "write_beam_serial.stm")
        res = run_save(a, beam, 1, ser)
        out = os.path.join(a.tmp, "write_beam_arrays.stm")
        res = run_save(a, beam, 2, out)
        check(os.path.exists(out), "beam .pvd with 2 ranks: written with its arrays %s"
              % res.stderr[-300:])
        if os.path.exists(out) and os.path.exists(ser):
            from paraview.simple import OpenDataFile, Delete
            r = OpenDataFile(ser)
            times = list(r.TimestepValues)[:3]
            Delete(r)
            got = serial(a, out, times, with_arrays=True)
            want = serial(a, ser, times, with_arrays=True)
            check(sorted(set(got[4][0][0]) - {"stm_group"}) == ["E", "ERROR", "RF", "S", "U", "VELO"] and
                  all(np.array_equal(got[4][j][0][k], want[4][j][0][k])
                      for j in range(len(times)) for k in want[4][j][0]),
                  "beam .pvd with 2 ranks: its arrays %s read back equal to the serial write"
                  % sorted(got[4][0][0]))
        res = run_save(a, beam, 2, out, drop=True)
        check(os.path.exists(out), "beam .pvd with 2 ranks and DropArrays: written %s"
              % res.stderr[-300:])
        if os.path.exists(out):
            got = serial(a, out, [0.0], with_arrays=True)
            check(not got[4][0][0] or list(got[4][0][0]) == ["stm_group"],
                  "beam .pvd with DropArrays: no array stored (%s)" % list(got[4][0][0]))
    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    if "--dump" in sys.argv or "--save" in sys.argv:
        main()  # under pvbatch: sys.exit would leave MPI without finalizing
    else:
        sys.exit(main())
