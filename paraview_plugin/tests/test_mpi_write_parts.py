"""Issue 16: the writer writes a partitioned dataset (.pstm, docs/format.md
"Partitioned datasets").  The driver (pvpython) runs `mpiexec -n N pvbatch` (N = 2, 4) on this
file with --save: every rank reads its piece of a .stm (with global point ids) and
SaveData writes one part per rank plus the index.  It then checks, part by part, with
the plugin's reader on each part file and the stm tool:

- the index: `pstm 1`, one `part` record per rank with a piece, its counts equal to
  the part's header, every part file present;
- the parts carry `stm_global_point_ids` and `stm_global_cell_ids`: together they
  hold every point and every cell of the serial read exactly once (cells compared
  through the point ids), and each cell's global id names its cell;
- one error reference: every part records the same reference extent, the diagonal of
  the bounding box of the whole dataset over all its frames, and every point of every
  part at several times is within MaxErrorRel of it of the serial read;
- with arrays (a bar with float and integer point and cell arrays, ArrayErrorRel):
  every part records for each float array the bound 1e-3 of its range over every
  piece and step, integers exact, the arrays' values within their bounds;
- a PVD input, whose reader gives rank 0 everything: the empty rank writes no part
  and the index lists one;
- a part that cannot be written (its path taken by a directory) fails SaveData on
  every rank: no index, no part left, a message naming the dataset;
- serial pvbatch to a .pstm writes one part;
- the index read back with the reader as one dataset (serially) has every point once
  in global id order within the bound, and its GlobalCellIds name the original cells;
- it reads back within twice the bound of the serial SaveData's file (both are within
  the bound of the original).
"""

import argparse
import os
import shutil
import subprocess
import sys

import numpy as np

failures = []
STRUCTURE = ("GlobalPointIds", "GlobalCellIds")


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    sys.stdout.flush()
    if not ok:
        failures.append(what)


def save(a):
    """Under pvbatch (every rank): the piece of a.file saved to a.out."""
    from paraview.simple import LoadPlugin, OpenDataFile, SaveData
    LoadPlugin(a.plugin, remote=False)
    proxy = OpenDataFile(a.file)
    props = {}
    for kv in filter(None, a.props.split(";")):
        k, v = kv.split("=", 1)
        props[k] = float(v) if "." in v or "e" in v else int(v)
    SaveData(a.out, proxy=proxy, **props)


def clean_env():
    return {k: v for k, v in os.environ.items()
            if not k.startswith(("OMPI_", "PMIX_", "ORTE_", "OPAL_"))}


def run_save(a, path, n, out, props=""):
    cmd = [a.pvbatch, os.path.abspath(__file__), "--save", "--plugin", a.plugin,
           "--file", path, "--out", out, "--props", props]
    if n > 1:
        cmd = [a.mpiexec, "--oversubscribe", "-n", str(n)] + cmd
        if os.geteuid() == 0:
            cmd.insert(1, "--allow-run-as-root")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=clean_env())


def read_index(path):
    """The index's records: (version, [(points, cells, relative path)])."""
    lines = [l.rstrip("\n") for l in open(path, encoding="utf-8")]
    lines = [l for l in lines if l.strip() and not l.startswith("#")]
    version = lines[0].split(" ")[1] if lines[0].startswith("pstm ") else None
    count = int(lines[1].split(" ")[1]) if lines[1].startswith("parts ") else -1
    parts = []
    for l in lines[2:]:
        f = l.split(" ", 3)
        parts.append((int(f[1]), int(f[2]), f[3]))
    return version, count, parts


def info(a, path):
    """`stm info` of a part: vertices, cells, reference_extent."""
    out = subprocess.run([a.stm, "info", path], capture_output=True, text=True).stdout
    res = {}
    for line in out.splitlines():
        f = line.split()
        if line.startswith("vertices:"):
            res["points"] = int(f[1])
        elif line.startswith("cells:"):
            res["cells"] = int(f[1])
        elif f[:1] == ["reference_extent"]:
            res["extent"] = float(f[1])
    return res


def read(path, t, arrays=True):
    """The reader's output of `path` at t: points, cells (as point-id tuples), arrays."""
    from paraview.simple import OpenDataFile, Delete
    from vtkmodules.util import numpy_support as ns
    r = OpenDataFile(path)
    r.UpdatePipeline(t)
    d = r.GetClientSideObject().GetOutputDataObject(0)
    xyz = ns.vtk_to_numpy(d.GetPoints().GetData()).astype(np.float64)
    off = ns.vtk_to_numpy(d.GetCells().GetOffsetsArray()).astype(np.int64)
    conn = ns.vtk_to_numpy(d.GetCells().GetConnectivityArray()).astype(np.int64)
    cells = [tuple(conn[off[i]:off[i + 1]]) for i in range(len(off) - 1)]
    res = {"xyz": xyz, "cells": cells, "times": list(r.TimestepValues), "point": {}, "cell": {},
           "fd": {}}
    if arrays:
        for tag, attrs in (("point", d.GetPointData()), ("cell", d.GetCellData())):
            for i in range(attrs.GetNumberOfArrays()):
                arr = attrs.GetArray(i)
                if arr is not None and arr.GetName() not in ("stm_group", "vtkGhostType"):
                    res[tag][arr.GetName()] = ns.vtk_to_numpy(arr).copy()
        fd = d.GetFieldData()
        for i in range(fd.GetNumberOfArrays()):
            arr = fd.GetArray(i)
            if arr is not None and arr.GetNumberOfTuples() == 1:
                res["fd"][arr.GetName()] = arr.GetTuple1(0)
    Delete(r)
    return res


def global_ids(part):
    ids = part["point"].get("stm_global_point_ids")
    return None if ids is None else ids.astype(np.int64)


def check_parts(a, name, src, index, ranks, bound_rel, float_arrays=()):
    """The checks of the module comment on the dataset `index` written from `src`."""
    check(os.path.exists(index), "%s: the index is written" % name)
    if not os.path.exists(index):
        return None
    version, count, parts = read_index(index)
    check(version == "1" and count == len(parts) == ranks,
          "%s: pstm 1, %d part records (%s, %d, %d)" % (name, ranks, version, count, len(parts)))
    base = os.path.dirname(index)
    infos = []
    for pts, cells, rel in parts:
        path = os.path.join(base, rel)
        ok = os.path.exists(path)
        i = info(a, path) if ok else {}
        infos.append(i)
        check(ok and i.get("points") == pts and i.get("cells") == cells,
              "%s: part %s exists with the index's counts %d, %d (%s)" % (name, rel, pts, cells, i))
    ser0 = read(src, 0.0)
    times = ser0["times"]
    # The whole dataset's bounding box over every frame.
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    frames = {}
    for t in times:
        s = ser0 if t == times[0] else read(src, t, arrays=bool(float_arrays))
        frames[t] = s
        lo, hi = np.minimum(lo, s["xyz"].min(0)), np.maximum(hi, s["xyz"].max(0))
    diag = float(np.linalg.norm(hi - lo))
    extents = [i.get("extent", -1) for i in infos]
    check(all(abs(e - diag) <= 1e-6 * diag for e in extents),
          "%s: every part records the reference extent %.6g of the whole dataset (%s)"
          % (name, diag, extents))
    picks = [times[0], times[len(times) // 2], times[-1]]
    seen_pts, seen_cells = np.zeros(len(ser0["xyz"]), np.int64), []
    worst, worst_arr, exact = 0.0, {}, True
    for pts, cells, rel in parts:
        path = os.path.join(base, rel)
        for t in picks:
            p = read(path, t)
            ids = global_ids(p)
            if ids is None:
                check(False, "%s: part %s has stm_global_point_ids" % (name, rel))
                return None
            want = frames[t]
            worst = max(worst, float(np.max(np.abs(p["xyz"] - want["xyz"][ids]))))
            for k in float_arrays:
                err = float(np.max(np.abs(p["point"][k].astype(np.float64) -
                                          want["point"][k][ids].astype(np.float64))))
                worst_arr[k] = max(worst_arr.get(k, 0.0), err)
            for k, v in want["point"].items():
                if k in float_arrays or k in STRUCTURE:
                    continue
                got = p["point"].get(k)
                exact = exact and got is not None and np.array_equal(got, v[ids])
            missing = [k for k in want["cell"] if k not in STRUCTURE and k not in p["cell"]]
            exact = exact and not missing
            if t == picks[0]:
                seen_pts[ids] += 1
                seen_cells += [tuple(sorted(ids[list(c)])) for c in p["cells"]]
                cids = p["cell"].get("stm_global_cell_ids")
                check(cids is not None and len(cids) == len(p["cells"]) and
                      all(tuple(sorted(ids[list(c)])) == tuple(sorted(ser0["cells"][g]))
                          for c, g in zip(p["cells"], cids.astype(np.int64))),
                      "%s: part %s has stm_global_cell_ids, each naming its cell of the serial "
                      "read" % (name, rel))
                for k in float_arrays:
                    bound = p["fd"].get("STM_point_%s_bound" % k, -1)
                    rng = max(float(np.max(frames[u]["point"][k])) for u in times) - \
                        min(float(np.min(frames[u]["point"][k])) for u in times)
                    check(abs(bound - 1e-3 * rng) <= 1e-9 * rng,
                          "%s: part %s records for %s the bound 1e-3 of its range over every "
                          "piece and step (%.6g, %.6g)" % (name, rel, k, bound, 1e-3 * rng))
    check(np.all(seen_pts >= 1), "%s: the parts hold every point (%d missing)"
          % (name, int(np.sum(seen_pts == 0))))
    check(sorted(seen_cells) == sorted(tuple(sorted(c)) for c in ser0["cells"]),
          "%s: the parts hold every cell exactly once (%d of %d)"
          % (name, len(seen_cells), len(ser0["cells"])))
    check(worst <= bound_rel * diag * (1 + 1e-9),
          "%s: every point within %g of the diagonal (%.4g <= %.4g)"
          % (name, bound_rel, worst, bound_rel * diag))
    for k, e in worst_arr.items():
        rng = max(float(np.max(frames[u]["point"][k])) for u in times) - \
            min(float(np.min(frames[u]["point"][k])) for u in times)
        check(e <= 1e-3 * rng * (1 + 1e-9), "%s: %s within its bound (%.4g <= %.4g)"
              % (name, k, e, 1e-3 * rng))
    check(exact, "%s: every other point array exact, every cell array present" % name)
    # The index read back as one dataset (the reader, serially): every point once, in
    # global id order, within the bound; every cell, its global id naming it.
    for t in picks:
        whole = read(index, t)
        want = frames[t]
        n_ok = len(whole["xyz"]) == len(want["xyz"]) and len(whole["cells"]) == len(want["cells"])
        check(n_ok, "%s: the index reads as one dataset of %d points and %d cells (%d, %d)"
              % (name, len(want["xyz"]), len(want["cells"]), len(whole["xyz"]), len(whole["cells"])))
        if not n_ok:
            break
        gc = whole["cell"].get("GlobalCellIds")
        check(gc is not None and all(tuple(sorted(c)) == tuple(sorted(want["cells"][g]))
                                     for c, g in zip(whole["cells"], gc.astype(np.int64))),
              "%s: the index read's GlobalCellIds name each cell of the original" % name)
        err = float(np.max(np.abs(whole["xyz"] - want["xyz"])))
        check(err <= bound_rel * diag * (1 + 1e-9),
              "%s: the index read at t=%g within the bound (%.4g <= %.4g)"
              % (name, t, err, bound_rel * diag))
    return diag


def compare_serial(name, index, serial, bound):
    """The parallel write against the serial SaveData of the same source: both within
    `bound` of the original, so within 2 x bound of each other, point for point (by
    global id: the index reads in global id order, the serial file in the source's)."""
    times = read(serial, 0.0, arrays=False)["times"]
    worst = 0.0
    for t in (times[0], times[len(times) // 2], times[-1]):
        par, ser = read(index, t, arrays=False), read(serial, t, arrays=False)
        if len(par["xyz"]) != len(ser["xyz"]):
            check(False, "%s: the index and the serial write have the same points (%d, %d)"
                  % (name, len(par["xyz"]), len(ser["xyz"])))
            return
        worst = max(worst, float(np.max(np.abs(par["xyz"] - ser["xyz"]))))
    check(worst <= 2 * bound * (1 + 1e-9),
          "%s: the parallel write reads back within 2 x the bound of the serial write "
          "(%.4g <= %.4g)" % (name, worst, 2 * bound))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--save", action="store_true")
    p.add_argument("--out")
    p.add_argument("--props", default="")
    p.add_argument("--plugin", required=True)
    p.add_argument("--file")
    p.add_argument("--pvbatch")
    p.add_argument("--mpiexec")
    p.add_argument("--tmp")
    p.add_argument("--data")
    p.add_argument("--stm")
    a = p.parse_args()
    if a.save:
        return save(a)
    from paraview.simple import LoadPlugin
    LoadPlugin(a.plugin, remote=False)
    tmp = os.path.join(a.tmp, "write_parts")
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)

    # A bar with arrays (test_pvbatch_fields' series) as one .stm with exact arrays,
    # the source of the pieces.
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from test_pvbatch_fields import make_series
    bar_pvd = make_series(os.path.join(tmp, "bar_series"))
    bar = os.path.join(tmp, "bar.stm")
    res = run_save(a, bar_pvd, 1, bar, "MaxErrorRel=0.0001")
    check(os.path.exists(bar), "bar: the source .stm is written %s" % res.stderr[-300:])
    sources = [("bar", bar, "MaxErrorRel=0.001;ArrayErrorRel=0.001", 1e-3, ("U", "T"))]
    samba = os.path.join(a.data or "", "samba", "samba")
    if os.path.isfile(samba + ".pc2"):
        out = os.path.join(tmp, "samba.stm")
        subprocess.run([a.stm, "encode", "--mesh", samba + ".obj", samba + ".pc2", "-o", out],
                       check=True, capture_output=True)
        sources.append(("samba", out, "MaxErrorRel=0.001", 1e-3, ()))
    for name, src, props, rel, floats in sources:
        if not os.path.exists(src):
            continue
        serial = os.path.join(tmp, "%s_serial.stm" % name)
        res = run_save(a, src, 1, serial, props)
        check(os.path.exists(serial), "%s: the serial SaveData writes %s" % (name, res.stderr[-300:]))
        for n in (2, 4):
            index = os.path.join(tmp, "%s_%d.pstm" % (name, n))
            res = run_save(a, src, n, index, props)
            check(res.returncode == 0, "%s, %d ranks: mpiexec pvbatch SaveData succeeds %s"
                  % (name, n, res.stderr[-400:]))
            diag = check_parts(a, "%s, %d ranks" % (name, n), src, index, n, rel, floats)
            if diag and os.path.exists(serial):
                compare_serial("%s, %d ranks" % (name, n), index, serial, rel * diag)

    # The PVD reader gives rank 0 the whole bar and rank 1 nothing: one part.
    index = os.path.join(tmp, "bar_pvd.pstm")
    res = run_save(a, bar_pvd, 2, index, "MaxErrorRel=0.001")
    check(res.returncode == 0 and os.path.exists(index),
          "bar .pvd, 2 ranks: written %s" % res.stderr[-300:])
    if os.path.exists(index):
        version, count, parts = read_index(index)
        check(count == 1 and parts[0][2] == "bar_pvd/bar_pvd_0.stm" and
              not os.path.exists(os.path.join(tmp, "bar_pvd", "bar_pvd_1.stm")),
              "bar .pvd, 2 ranks: the empty rank writes no part, the index lists one (%s)" % parts)

    # Serial pvbatch: one part.
    index = os.path.join(tmp, "bar_serial.pstm")
    res = run_save(a, bar, 1, index, "MaxErrorRel=0.001")
    check(res.returncode == 0 and os.path.exists(index),
          "bar, serial: written %s" % res.stderr[-300:])
    if os.path.exists(index):
        version, count, parts = read_index(index)
        whole = read(bar, 0.0, arrays=False)
        check(count == 1 and parts[0][0] == len(whole["xyz"]) and parts[0][1] == len(whole["cells"]),
              "bar, serial: one part with every point and cell (%s)" % parts)

    # A part that cannot be written: its path is a directory.  No index, no part.
    index = os.path.join(tmp, "bar_fail.pstm")
    os.makedirs(os.path.join(tmp, "bar_fail", "bar_fail_1.stm"))
    res = run_save(a, bar, 2, index, "MaxErrorRel=0.001")
    left = sorted(os.listdir(os.path.join(tmp, "bar_fail")))
    check(not os.path.exists(index) and left == ["bar_fail_1.stm"] and
          "Cannot write " + index in res.stdout + res.stderr,
          "bar, 2 ranks, a part's path taken: no index, no part left (%s), the dataset named (%s)"
          % (left, (res.stdout + res.stderr)[-400:]))

    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    if "--save" in sys.argv:
        main()  # under pvbatch: sys.exit would leave MPI without finalizing
    else:
        sys.exit(main())
