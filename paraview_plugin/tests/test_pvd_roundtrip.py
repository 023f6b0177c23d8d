"""pvpython test of the converter: .pvd (.vtu and .vtp) -> .stm through pvd2stm.py
(ParaView's PVD reader + pystm's encoder) stays within the codec's error bound (by
default the trajectory codec: KG <= the 0.5 % target; with --max-error-rel X every
coordinate within X times the bounding-box diagonal; with --codec paper and omega w,
KG <= 100*sqrt(1-w) percent), the report gives the file's recorded figures (KG, motion
error, max error) as an independent measurement finds them, .stm -> .pvd gives back
exactly the reader's frames, codec parameters reach the file, float64 points far from
the origin stay float64 and within the target, a series whose motion the file cannot
keep exits 3 (the file complete) unless --accept-miss, and a series whose
connectivity changes is refused with a clear error and no output file.  Exit 77
(skipped) when pystm is not installed (scripts/python_setup.sh)."""
import argparse
import json
import glob
import math
import os
import subprocess
import sys

import numpy as np

SCRIPTS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts")
sys.path.insert(0, SCRIPTS)
import anim2pvd  # noqa: E402
import pvd2stm  # noqa: E402

from paraview.simple import Delete, LoadPlugin, OpenDataFile, PVDReader  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def run_pvd2stm(a, *args):
    cmd = [a.pvpython, os.path.join(SCRIPTS, "pvd2stm.py"), *args, "--plugin", a.plugin,
           "--pystm", a.pystm, "--json"]
    return subprocess.run(cmd, capture_output=True, text=True)


def errors(original, decoded):
    """KG error in percent (E(A) = each frame's centroid) and max |a - a'|, in float64
    numpy: independent of libstm's metrics and of the file's record."""
    a = np.asarray(original, np.float64)
    b = np.asarray(decoded, np.float64)
    centred = a - a.mean(axis=1, keepdims=True)
    denom = np.linalg.norm(centred)
    kg = 100.0 * np.linalg.norm(a - b) / denom if denom > 0 else float("nan")
    return kg, float(np.abs(a - b).max())


def motion(original, decoded):
    """Motion error in percent, float64 numpy (docs/metrics.md)."""
    a = np.asarray(original, np.float64)
    b = np.asarray(decoded, np.float64)
    da, db = a - a[:1], b - b[:1]
    return 100.0 * float(np.linalg.norm(da - db) / np.linalg.norm(da))


def stm_info(a, path):
    res = subprocess.run([a.stm, "info", "--json", path], capture_output=True, text=True)
    return json.loads(res.stdout) if res.returncode == 0 else None


def diagonal(frames):
    pts = frames.reshape(-1, 3).astype(np.float64)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def roundtrip(a, name, frames, times, faces, polydata, omega=None, max_error_rel=None):
    """omega: --codec paper --mode adaptive --omega w, KG <= 100*sqrt(1-w); max_error_rel:
    the default codec with --max-error-rel X, every coordinate within X * diagonal;
    neither: the defaults (the trajectory codec, long blocks), KG <= 0.5 %."""
    ext = "vtp" if polydata else "vtu"
    tag = "paper" if omega is not None else "rel" if max_error_rel is not None else "default"
    what = "%s.%s (%s)" % (name, ext, tag)
    pvd = os.path.join(a.tmp, "%s_%s.pvd" % (name, ext))
    stm = os.path.join(a.tmp, "%s_%s_%s.stm" % (name, ext, tag))
    back = os.path.join(a.tmp, "%s_%s_%s_back.pvd" % (name, ext, tag))
    if not os.path.isfile(pvd):
        anim2pvd.write_series(frames, times, faces, pvd, polydata)

    if omega is not None:
        args, codec = ["--codec", "paper", "--mode", "adaptive", "--omega", str(omega)], 1
    elif max_error_rel is not None:
        args, codec = ["--max-error-rel", str(max_error_rel)], 3
    else:
        args, codec = [], 3
    res = run_pvd2stm(a, pvd, stm, *args)
    check(res.returncode == 0, "%s: pvd2stm .pvd -> .stm succeeds %s" % (what, res.stderr[-400:]))
    if res.returncode:
        return
    report = json.loads(res.stdout[res.stdout.index("{"):])
    check(report["frames"] == len(frames), "%s: %d frames written" % (what, len(frames)))
    check(report["codec"] == ("paper" if omega is not None else "trajectory") and
          report["mode"] == ("adaptive" if omega is not None else "long"),
          "%s: the report lists codec %s, mode %s" % (what, report["codec"], report["mode"]))
    for key in ("target_kg", "target_sted", "max_error_bound", "max_error_rel", "omega",
                "quant_bits", "block", "groups"):
        check(key in report, "%s: the report lists %s" % (what, key))
    info = stm_info(a, stm)
    check(info is not None and {s["codec"] for s in info["segments"]} == {codec},
          "%s: every segment has codec %d" % (what, codec))
    check(report["output_bytes"] < report["input_bytes"],
          "%s: %d -> %d bytes" % (what, report["input_bytes"], report["output_bytes"]))

    # Check independently of the script: the plugin's reader against the originals.
    reader = OpenDataFile(stm)
    got_times, decoded = pvd2stm.point_frames(reader, stm)
    Delete(reader)
    check(np.allclose(got_times, times, rtol=0, atol=1e-6), "%s: times kept" % what)
    kg, maxerr = errors(frames, decoded)
    if omega is not None:
        bound = 100 * math.sqrt(1 - omega)
        check(kg <= bound, "%s: KG %.4f %% <= 100*sqrt(1-%g) = %.3f %% (max error %g)"
              % (what, kg, omega, bound, maxerr))
    elif max_error_rel is not None:
        diag = diagonal(frames)
        check(0 < maxerr <= max_error_rel * diag,
              "%s: max error %g <= %g * diagonal %g = %g (KG %.4f %%)"
              % (what, maxerr, max_error_rel, diag, max_error_rel * diag, kg))
        check(abs(report["diagonal"] - diag) <= 1e-9 * diag, "%s: pvd2stm reports the diagonal" % what)
        extent = info["params"].get("reference_extent") if info else None
        check(extent is not None and abs(extent - diag) <= 1e-9 * diag,
              "%s: the whole series' diagonal is the file's reference extent (%s, %g)"
              % (what, extent, diag))
    else:
        check(0 < kg <= 0.5 * (1 + 1e-4), "%s: KG %.4f %% <= the 0.5 %% target (max error %g)"
              % (what, kg, maxerr))
    # The report is the file's record (libstm's measure against the points as given).
    check(abs(kg - report["kg_error_percent"]) <= 1e-6 * kg,
          "%s: pvd2stm reports that KG (%.9g, %.9g)" % (what, report["kg_error_percent"], kg))
    check(maxerr <= report["max_error"] * (1 + 1e-9) and
          abs(maxerr - report["max_error"]) <= 1e-5 * maxerr,
          "%s: pvd2stm reports that max error (%g, %g)" % (what, report["max_error"], maxerr))
    m = motion(frames, decoded)
    check(report.get("motion_error_percent") is not None and
          abs(m - report["motion_error_percent"]) <= 1e-4 * m,
          "%s: pvd2stm reports the motion error (%s, %g)"
          % (what, report.get("motion_error_percent"), m))
    check(report.get("missed") == [] and report.get("input_precision") == 32,
          "%s: nothing missed, float32 points recorded as such" % what)

    res = run_pvd2stm(a, stm, back, "--reference", pvd)
    check(res.returncode == 0, "%s: pvd2stm .stm -> .pvd succeeds %s" % (what, res.stderr[-400:]))
    if res.returncode:
        return
    src = PVDReader(FileName=back)
    _, again = pvd2stm.point_frames(src, back)
    Delete(src)
    check(np.array_equal(again, decoded), "%s: the .pvd written back holds the reader's frames exactly"
          % what)


def float64_series(a, frames, times, faces):
    """Double points 4e6 from the origin stay float64 (the file records float64 input,
    read back within the KG target, where float32 would round them to 0.25-0.5); a
    motion scaled by 1e-6 is kept within the 5 % motion target (libstm codes it as the
    first frame plus the displacement); a motion target no codec can reach (1e-6 %)
    exits 3 with the file complete, or 0 with --accept-miss."""
    far = frames.astype(np.float64) + np.array([5e5, 4e6, 0.0])
    pvd = os.path.join(a.tmp, "far64.pvd")
    stm = os.path.join(a.tmp, "far64.stm")
    back = os.path.join(a.tmp, "far64_back.pvd")
    anim2pvd.write_series(far, times, faces, pvd, dtype=np.float64)
    res = run_pvd2stm(a, pvd, stm)
    check(res.returncode == 0, "float64: pvd2stm succeeds %s" % res.stderr[-400:])
    if res.returncode == 0:
        report = json.loads(res.stdout[res.stdout.index("{"):])
        check(report["points_dtype"] == "float64" and report["input_precision"] == 64,
              "float64: the points go in as float64 (%s, %s)"
              % (report["points_dtype"], report["input_precision"]))
        res = run_pvd2stm(a, stm, back, "--reference", pvd)
        check(res.returncode == 0, "float64: .stm -> .pvd succeeds %s" % res.stderr[-400:])
        src = PVDReader(FileName=back)
        _, again = pvd2stm.point_frames(src, back)
        Delete(src)
        kg, maxerr = errors(far, again)
        check(again.dtype == np.float64 and kg <= 0.5 * (1 + 1e-6) and maxerr < 0.05,
              "float64: back as float64 within the KG target (%s, KG %.4f %%, max %g)"
              % (again.dtype, kg, maxerr))
        check(abs(kg - report["kg_error_percent"]) <= 1e-6 * kg,
              "float64: the report's KG is the decode's (%.9g, %.9g)"
              % (report["kg_error_percent"], kg))

    small = frames[:1].astype(np.float64) + 1e-6 * (frames - frames[:1])
    pvd = os.path.join(a.tmp, "frozen64.pvd")
    stm = os.path.join(a.tmp, "frozen64.stm")
    if os.path.exists(stm):
        os.remove(stm)
    anim2pvd.write_series(small, times, faces, pvd, dtype=np.float64)
    res = run_pvd2stm(a, pvd, stm)
    check(res.returncode == 0, "small motion: kept at the defaults (%d, %s)"
          % (res.returncode, res.stderr.strip()[-300:]))
    if res.returncode == 0:
        report = json.loads(res.stdout[res.stdout.index("{"):])
        check(report["motion_error_percent"] <= 5 * (1 + 1e-6),
              "small motion: the motion error %.4g %% <= 5 %%" % report["motion_error_percent"])
    os.remove(stm)
    res = run_pvd2stm(a, pvd, stm, "--target-motion", "1e-6")
    check(res.returncode == 3 and "misses the motion target" in res.stderr and
          "--accept-miss" in res.stderr,
          "missed target: exit 3 naming the motion target (%d, %s)"
          % (res.returncode, res.stderr.strip()[-300:]))
    info = stm_info(a, stm)
    check(info is not None and info["frames"] == len(times) and not info["truncated"],
          "missed target: the file is complete and valid")
    res = run_pvd2stm(a, pvd, stm, "--accept-miss", "--target-motion", "1e-6")
    check(res.returncode == 0 and "warning" in res.stderr,
          "missed target: --accept-miss exits 0 with a warning (%d)" % res.returncode)


def voxel_cells(a):
    """A series of voxels and pixels: stored as hexahedra and quads with the same points;
    a quadratic tetrahedron is stored as it is; a Lagrange tetrahedron is refused by
    name."""
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid, vtkCellArray
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter
    def series(name, cells, npts):
        files = []
        for step in range(3):
            g = vtkUnstructuredGrid()
            p = vtkPoints()
            for i in range(npts):
                p.InsertNextPoint(i % 3, (i // 3) % 2 + 0.01 * step * i, i // 6)
            g.SetPoints(p)
            for t, ids in cells:
                g.InsertNextCell(t, len(ids), ids)
            f = os.path.join(a.tmp, "%s_%d.vtu" % (name, step))
            w = vtkXMLUnstructuredGridWriter()
            w.SetFileName(f)
            w.SetInputData(g)
            w.Write()
            files.append(os.path.basename(f))
        pvd = os.path.join(a.tmp, name + ".pvd")
        pvd2stm.write_pvd(pvd, [0.0, 1.0, 2.0], files)
        return pvd
    vox = [(11, [0, 1, 3, 4, 6, 7, 9, 10]), (11, [1, 2, 4, 5, 7, 8, 10, 11]), (8, [6, 7, 9, 10])]
    pvd = series("voxels", vox, 12)
    stm = os.path.join(a.tmp, "voxels.stm")
    res = run_pvd2stm(a, pvd, stm)
    check(res.returncode == 0, "voxels: pvd2stm converts voxels and pixels %s" % res.stderr[-300:])
    if res.returncode == 0:
        from paraview.simple import OpenDataFile, Delete
        r = OpenDataFile(stm)
        r.UpdatePipeline(0.0)
        d = r.GetClientSideObject().GetOutputDataObject(0)
        types = [d.GetCellType(c) for c in range(d.GetNumberOfCells())]
        hex0 = [d.GetCell(0).GetPointId(i) for i in range(8)]
        check(types == [12, 12, 9] and hex0 == [0, 1, 4, 3, 6, 7, 10, 9],
              "voxels: read back as hexahedra and a quad in their point order (%s, %s)"
              % (types, hex0))
        Delete(r)
    pvd = series("quadratic", [(24, list(range(10)))], 10)
    stm = os.path.join(a.tmp, "quadratic.stm")
    res = run_pvd2stm(a, pvd, stm)
    check(res.returncode == 0, "quadratic: pvd2stm stores a quadratic tetrahedron %s"
          % res.stderr[-300:])
    if res.returncode == 0:
        from paraview.simple import OpenDataFile, Delete
        r = OpenDataFile(stm)
        r.UpdatePipeline(0.0)
        d = r.GetClientSideObject().GetOutputDataObject(0)
        ids = [d.GetCell(0).GetPointId(i) for i in range(d.GetCell(0).GetNumberOfPoints())]
        check(d.GetNumberOfCells() == 1 and d.GetCellType(0) == 24 and ids == list(range(10)),
              "quadratic: read back as a quadratic tetrahedron in its point order (%s)" % ids)
        Delete(r)
    pvd = series("lagrange", [(71, list(range(10)))], 10)
    stm = os.path.join(a.tmp, "lagrange.stm")
    res = run_pvd2stm(a, pvd, stm)
    check(res.returncode != 0 and "vtkLagrangeTetra (VTK type 71)" in res.stderr
          and "Lagrange" in res.stderr and not os.path.exists(stm),
          "lagrange: a Lagrange tetrahedron is refused by name (%s)" % res.stderr[-200:])


def read_arrays(a, pvd):
    """Every point and cell array of every step of a .pvd, as ParaView's PVD reader
    gives them: {(association, name): [F, N] or [F, N, C]}, and the times."""
    src = PVDReader(FileName=pvd)
    gathered = {}
    times, _ = pvd2stm.point_frames(src, pvd, arrays=gathered)
    Delete(src)
    out = {}
    for key, e in gathered.items():
        if key[1] == "stm_group":
            continue
        out[key] = np.stack([e["steps"][i] for i in range(len(times))])
    return out


def value_range(v):
    f = v[np.isfinite(v)].astype(np.float64)
    return float(f.max() - f.min())


def field_arrays(a):
    """Real solver output (the beam's six float64 point arrays): every array stored,
    exactly by default (back bit for bit in .stm -> .pvd), within --array-error-rel of
    its range over the whole series on every value when bounded (--array-bound for
    one), the report giving each array's bound, bytes and measured error; dropping
    named arrays and refusing unknown names still work."""
    pvd = os.path.join(a.data, "fields", "beam", "beam.pvd")
    if not os.path.isfile(pvd):
        print("skip fields: no shared data")
        return
    original = read_arrays(a, pvd)
    names = sorted(n for (_, n) in original)
    check(names == ["E", "ERROR", "RF", "S", "U", "VELO"], "fields: the beam has %s" % names)
    array_bytes = {}
    for tag, args, rel in (("exact", [], {}),
                           ("bounded", ["--array-error-rel", "1e-3", "--array-bound", "ERROR=1e-5"],
                            dict({n: 1e-3 for n in names}, ERROR=1e-5))):
        stm = os.path.join(a.tmp, "beam_%s.stm" % tag)
        back = os.path.join(a.tmp, "beam_%s_back.pvd" % tag)
        res = run_pvd2stm(a, pvd, stm, *args)
        check(res.returncode == 0, "fields %s: pvd2stm stores the arrays %s" % (tag, res.stderr[-400:]))
        if res.returncode:
            continue
        report = json.loads(res.stdout[res.stdout.index("{"):])
        listed = {(x["association"], x["name"]): x for x in report["arrays"]}
        check(set(listed) == set(original) and report["dropped_arrays"] == [],
              "fields %s: the report lists every array stored (%s)" % (tag, sorted(listed)))
        raw = sum(v.nbytes for v in original.values())
        cells = 2880 + 4 * (2881 + 8 * 2880)  # 2880 hexahedra: types, offsets, ids
        check(report["arrays_raw_bytes"] == raw and report["positions_raw_bytes"] ==
              40 * 3969 * 3 * 8 and report["stored_raw_bytes"] ==
              report["positions_raw_bytes"] + raw + 8 * report["frames"] + cells,
              "fields %s: the ratio counts positions, times, cells and arrays (%d raw bytes "
              "of arrays, %d in all)" % (tag, raw, report["stored_raw_bytes"]))
        array_bytes[tag] = sum(x["bytes"] for x in report["arrays"])
        check(sum(x["bytes"] for x in report["arrays"]) < report["output_bytes"],
              "fields %s: the arrays' bytes are part of the file's" % tag)
        res = run_pvd2stm(a, stm, back)
        check(res.returncode == 0, "fields %s: .stm -> .pvd succeeds %s" % (tag, res.stderr[-400:]))
        if res.returncode:
            continue
        again = read_arrays(a, back)
        check(set(again) == set(original), "fields %s: every array comes back (%s)"
              % (tag, sorted(again)))
        for key, want in sorted(original.items()):
            got = again.get(key)
            entry = listed.get(key, {})
            if got is None or got.shape != want.shape or got.dtype != want.dtype:
                check(False, "fields %s: %s back as %s %s (want %s %s)"
                      % (tag, key[1], None if got is None else got.dtype,
                         None if got is None else got.shape, want.dtype, want.shape))
                continue
            if not rel:
                check(got.tobytes() == want.tobytes() and entry.get("bound") == 0 and
                      entry.get("max_error") == 0 and not entry.get("static"),
                      "fields exact: %s back bit for bit, reported exact" % key[1])
            else:
                bound = rel[key[1]] * value_range(want)
                err = float(np.abs(got.astype(np.float64) - want).max())
                check(err <= bound, "fields bounded: %s within %g of its range: max error %g "
                      "<= %g" % (key[1], rel[key[1]], err, bound))
                check(0 < entry.get("bound", 0) <= bound * (1 + 1e-12) and
                      abs(entry.get("reference_range", 0) - value_range(want)) <=
                      1e-12 * value_range(want) and
                      abs(entry.get("max_error", -1) - err) <= 1e-6 * bound,
                      "fields bounded: %s reported with its bound %g (of range %g) and "
                      "measured error %g (%s)" % (key[1], entry.get("bound", 0),
                                                  entry.get("reference_range", 0),
                                                  entry.get("max_error", -1), err))
    if len(array_bytes) == 2:
        check(array_bytes["bounded"] < array_bytes["exact"] / 10,
              "fields: bounded arrays take less than a tenth of the exact ones (%s)"
              % array_bytes)
    stm = os.path.join(a.tmp, "beam_drop.stm")
    res = run_pvd2stm(a, pvd, stm, "--drop-arrays", "U,VELO")
    check(res.returncode == 0, "fields: --drop-arrays U,VELO converts %s" % res.stderr[-300:])
    if res.returncode == 0:
        report = json.loads(res.stdout[res.stdout.index("{"):])
        check(sorted(x["name"] for x in report["arrays"]) == ["E", "ERROR", "RF", "S"] and
              "point array U (double, 3 components)" in report["dropped_arrays"],
              "fields: the dropped arrays are listed, the others stored (%s, %s)"
              % ([x["name"] for x in report["arrays"]], report["dropped_arrays"]))
    res = run_pvd2stm(a, pvd, stm, "--drop-arrays", "U,no_such_array")
    check(res.returncode != 0 and "no_such_array" in res.stderr,
          "fields: --drop-arrays naming an array no step has is refused (%s)"
          % res.stderr[-300:])
    res = run_pvd2stm(a, pvd, stm, "--array-bound", "nope=1e-3")
    check(res.returncode == 2 and "nope" in res.stderr,
          "fields: --array-bound naming no array is refused (%s)" % res.stderr[-200:])
    res = run_pvd2stm(a, pvd, stm, "--drop-all-arrays", "--json")
    check(res.returncode == 0, "fields: --drop-all-arrays converts %s" % res.stderr[-400:])
    if res.returncode == 0:
        report = json.loads(res.stdout)
        check(report["arrays"] == [] and any(d == "point array U (double, 3 components)"
                                             for d in report["dropped_arrays"]),
              "fields: the report lists the dropped arrays (%s)" % report["dropped_arrays"])
        raw = report["frames"] * report["vertices"] * 3 * 8
        check(raw < report["stored_raw_bytes"] < raw * 1.5,
              "fields: without arrays the ratio counts the stored positions (%d raw bytes "
              "for %d of positions)" % (report["stored_raw_bytes"], raw))


def field_rms(a):
    """--array-rms-rel X: every time-varying float array of the beam comes back with an
    RMS error, measured here on every segment (fixed blocks of 16 frames), within X
    times its range over the whole series (--array-rms NAME=REL for one array); with
    --array-bound too, every value within the bound as well; the report gives the
    target and the RMS libstm measured; an unknown name, a value out of [0, 1] and a
    target on nothing float are refused."""
    pvd = os.path.join(a.data, "fields", "beam", "beam.pvd")
    if not os.path.isfile(pvd):
        print("skip field RMS: no shared data")
        return
    original = read_arrays(a, pvd)
    names = sorted(n for (_, n) in original)
    target = dict({n: 1e-3 for n in names}, ERROR=1e-4)
    stm = os.path.join(a.tmp, "beam_rms.stm")
    back = os.path.join(a.tmp, "beam_rms_back.pvd")
    res = run_pvd2stm(a, pvd, stm, "--array-rms-rel", "1e-3", "--array-rms", "ERROR=1e-4",
                      "--array-bound", "S=1e-3", "--mode", "fixed", "--block", "16",
                      "--max-error-rel", "1e-5")
    check(res.returncode == 0, "field RMS: pvd2stm stores the arrays %s" % res.stderr[-400:])
    if res.returncode:
        return
    report = json.loads(res.stdout[res.stdout.index("{"):])
    listed = {x["name"]: x for x in report["arrays"]}
    info = stm_info(a, stm)
    segments = [(s["first_frame"], s["last_frame"] + 1) for s in info["segments"]] if info else []
    check(len(segments) == 3, "field RMS: 40 steps in blocks of 16 are 3 segments (%s)" % segments)
    res = run_pvd2stm(a, stm, back)
    check(res.returncode == 0, "field RMS: .stm -> .pvd succeeds %s" % res.stderr[-400:])
    if res.returncode:
        return
    again = read_arrays(a, back)
    for key, want in sorted(original.items()):
        name = key[1]
        got = again.get(key)
        if got is None or got.shape != want.shape:
            check(False, "field RMS: %s comes back" % name)
            continue
        rng = value_range(want)
        err = got.astype(np.float64) - want
        worst = max(float(np.sqrt(np.mean(err[f:e] ** 2))) for f, e in segments)
        entry = listed.get(name, {})
        check(worst <= target[name] * rng and entry.get("bound", 0) > 0 and
              not entry.get("missed"),
              "field RMS: %s's RMS error within %g of its range on every segment (%g <= %g)"
              % (name, target[name], worst, target[name] * rng))
        check(entry.get("rms_error_rel") == target[name] and
              abs(entry.get("rms_error", -1) - float(np.sqrt(np.mean(err ** 2)))) <=
              1e-6 * target[name] * rng,
              "field RMS: %s reported with its target and the RMS measured (%s)"
              % (name, {k: entry.get(k) for k in ("rms_error_rel", "rms_error")}))
        if name == "S":
            check(float(np.abs(err).max()) <= 1e-3 * rng,
                  "field RMS: S within its bound too (%g)" % float(np.abs(err).max()))
    for bad, what in ((("--array-rms", "nope=1e-3"), "nope"),
                      (("--array-rms", "U=2"), "--array-rms U=2"),
                      (("--array-rms-rel", "-1"), "")):
        res = run_pvd2stm(a, pvd, stm, *bad)
        check(res.returncode != 0 and what in res.stderr,
              "field RMS: %s is refused (%s)" % (" ".join(bad), res.stderr[-200:]))


def synthetic_arrays(a):
    """What the beam lacks: cell data, integer and static arrays, float32 ones; and
    arrays that cannot be stored (strings, bits, a component count that changes, an
    array missing from a step), refused by name unless dropped."""
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonCore import vtkBitArray, vtkPoints, vtkStringArray
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter
    nx, steps = 6, 4
    rng = np.random.default_rng(11)
    npts = nx * nx * 2
    cells = []
    for i in range(nx - 1):
        for j in range(nx - 1):
            b = i * nx + j
            cells.append([b, b + 1, b + nx + 1, b + nx,
                          b + nx * nx, b + 1 + nx * nx, b + nx + 1 + nx * nx, b + nx + nx * nx])
    ncells = len(cells)
    base = np.array([(i % nx, (i // nx) % nx, i // (nx * nx)) for i in range(npts)], float)
    fields = {
        ("point", "temperature"): [rng.random(npts).astype(np.float32) for _ in range(steps)],
        ("point", "GlobalNodeId"): [np.arange(npts, dtype=np.int64)] * steps,
        ("point", "velocity"): [rng.standard_normal((npts, 3)) for _ in range(steps)],
        ("cell", "von_mises"): [rng.random(ncells) * 1e3 for _ in range(steps)],
        ("cell", "material_id"): [(np.arange(ncells) % 3).astype(np.int8)] * steps,
        ("cell", "counts"): [rng.integers(0, 60000, (ncells, 2)).astype(np.uint16)
                             for _ in range(steps)],
    }

    def series(name, extra=None):
        files = []
        for step in range(steps):
            g = vtkUnstructuredGrid()
            p = vtkPoints()
            p.SetData(numpy_support.numpy_to_vtk(base + 0.05 * step * np.sin(base), deep=1))
            g.SetPoints(p)
            for c in cells:
                g.InsertNextCell(12, 8, c)
            for (assoc, n), vals in fields.items():
                va = numpy_support.numpy_to_vtk(np.ascontiguousarray(vals[step]), deep=1)
                va.SetName(n)
                (g.GetPointData() if assoc == "point" else g.GetCellData()).AddArray(va)
            if extra:
                extra(g, step)
            f = os.path.join(a.tmp, "%s_%d.vtu" % (name, step))
            w = vtkXMLUnstructuredGridWriter()
            w.SetFileName(f)
            w.SetInputData(g)
            w.Write()
            files.append(os.path.basename(f))
        pvd = os.path.join(a.tmp, name + ".pvd")
        pvd2stm.write_pvd(pvd, [0.1 * i for i in range(steps)], files)
        return pvd

    pvd = series("synth")
    stm = os.path.join(a.tmp, "synth.stm")
    back = os.path.join(a.tmp, "synth_back.pvd")
    res = run_pvd2stm(a, pvd, stm, "--array-error-rel", "1e-4")
    check(res.returncode == 0, "synthetic: pvd2stm stores point and cell arrays %s"
          % res.stderr[-400:])
    if res.returncode == 0:
        report = json.loads(res.stdout[res.stdout.index("{"):])
        listed = {(x["association"], x["name"]): x for x in report["arrays"]}
        check(set(listed) == set(fields), "synthetic: every array listed (%s)" % sorted(listed))
        statics = sorted(n for (_, n), x in listed.items() if x["static"])
        check(statics == ["GlobalNodeId", "material_id"],
              "synthetic: the arrays identical in every step are static (%s)" % statics)
        check(all((x["bound"] > 0) == (x["dtype"].startswith("float") and not x["static"])
                  for x in listed.values()),
              "synthetic: only time-varying float arrays take the bound (%s)"
              % {n: x["bound"] for (_, n), x in listed.items()})
        res = run_pvd2stm(a, stm, back)
        check(res.returncode == 0, "synthetic: .stm -> .pvd succeeds %s" % res.stderr[-400:])
        original = read_arrays(a, pvd)
        again = read_arrays(a, back) if res.returncode == 0 else {}
        for key, want in sorted(original.items()):
            got = again.get(key)
            ok = got is not None and got.shape == want.shape and got.dtype == want.dtype
            if ok and listed[key]["bound"] == 0:
                ok = got.tobytes() == want.tobytes()
                how = "bit for bit"
            elif ok:
                err = float(np.abs(got.astype(np.float64) - want).max())
                ok = err <= 1e-4 * value_range(want)
                how = "within 1e-4 of its range (%g)" % err
            else:
                how = "with its dtype and shape (%s)" % (None if got is None else
                                                          (got.dtype, got.shape))
            check(ok, "synthetic: %s array %s (%s) back %s" % (key[0], key[1], want.dtype, how))

    def strings(g, step):
        s = vtkStringArray()
        s.SetName("label")
        for _ in range(npts):
            s.InsertNextValue("x")
        g.GetPointData().AddArray(s)
        b = vtkBitArray()
        b.SetName("flags")
        b.SetNumberOfTuples(ncells)
        g.GetCellData().AddArray(b)
        if step != 2:
            va = numpy_support.numpy_to_vtk(np.zeros(npts), deep=1)
            va.SetName("partial")
            g.GetPointData().AddArray(va)
        va = numpy_support.numpy_to_vtk(np.zeros((npts, 1 if step < 3 else 3)), deep=1)
        va.SetName("shifting")
        g.GetPointData().AddArray(va)
    pvd = series("unstorable", strings)
    stm = os.path.join(a.tmp, "unstorable.stm")
    if os.path.exists(stm):
        os.remove(stm)  # from an earlier run
    res = run_pvd2stm(a, pvd, stm)
    err = res.stderr
    check(res.returncode == 1 and "point array label (string" in err and
          "cell array flags (bit" in err and "point array partial" in err and
          "missing from time step 2" in err and "point array shifting" in err and
          "1 component at time step 0 and 3 at time step 3" in err and
          "--drop-arrays flags,label,partial,shifting" in err and not os.path.exists(stm),
          "synthetic: strings, bits, a missing step and changing components are refused by "
          "name, no file (%s)" % err[-600:])
    res = run_pvd2stm(a, pvd, stm, "--drop-arrays", "flags,label,partial,shifting")
    check(res.returncode == 0, "synthetic: they convert when dropped %s" % res.stderr[-300:])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--pvpython", required=True)
    p.add_argument("--stm", required=True, help="the stm tool (stm info: segment codecs)")
    p.add_argument("--scripts")
    p.add_argument("--tmp", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--pystm", required=True, help="virtual environment of pystm")
    a = p.parse_args()
    os.makedirs(a.tmp, exist_ok=True)
    probe = subprocess.run([a.pvpython, "-c", "import sys; sys.path.insert(0, %r); import "
                            "pvd2stm; pvd2stm.import_pystm(%r)" % (SCRIPTS, a.pystm)],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        print("skipped: pystm is not importable from %s (run scripts/python_setup.sh): %s"
              % (a.pystm, probe.stderr.strip()[-300:]))
        return 77
    LoadPlugin(a.plugin, remote=False)

    obj, pc2 = os.path.join(a.tmp, "rt_sheet.obj"), os.path.join(a.tmp, "rt_sheet.pc2")
    anim2pvd.write_sheet(obj, pc2, frames=50)
    _, faces = anim2pvd.read_obj(obj)
    frames, times = anim2pvd.read_pc2(pc2)
    roundtrip(a, "sheet", frames, times, faces, polydata=False)
    roundtrip(a, "sheet", frames, times, faces, polydata=True)
    roundtrip(a, "sheet", frames, times, faces, polydata=False, max_error_rel=1e-3)
    roundtrip(a, "sheet", frames, times, faces, polydata=False, omega=0.999)
    roundtrip(a, "sheet", frames, times, faces, polydata=True, omega=0.99)

    real = os.path.join(a.data, "robot-dance", "robot-dance")
    if os.path.isfile(real + ".pc2"):
        _, faces_r = anim2pvd.read_obj(real + ".obj")
        frames_r, times_r = anim2pvd.read_pc2(real + ".pc2", 60)
        roundtrip(a, "robot-dance", frames_r, times_r, faces_r, polydata=False)
        roundtrip(a, "robot-dance", frames_r, times_r, faces_r, polydata=False, max_error_rel=1e-3)
        roundtrip(a, "robot-dance", frames_r, times_r, faces_r, polydata=False, omega=0.999)
    else:
        print("skip robot-dance: no shared data")

    # Codec parameters reach the file (quantized PCA, fixed mode, 12 bits, 10-frame blocks).
    pvd = os.path.join(a.tmp, "sheet_vtu.pvd")
    stm = os.path.join(a.tmp, "sheet_params.stm")
    res = run_pvd2stm(a, pvd, stm, "--codec", "quantized", "--mode", "fixed", "--quant-bits", "12",
                      "--block", "10")
    check(res.returncode == 0, "parameters: pvd2stm succeeds %s" % res.stderr[-400:])
    if res.returncode == 0:
        reader = OpenDataFile(stm)
        segments, cases = set(), set()
        for t in times:
            reader.UpdatePipeline(t)
            fd = reader.GetClientSideObject().GetOutputDataObject(0).GetFieldData()
            segments.add(fd.GetArray("stm_segment").GetValue(0))
            cases.add(fd.GetArray("stm_segment_case").GetValue(0))
        check(segments == set(range(5)), "parameters: 50 frames in 10-frame fixed blocks = 5 segments")
        check(cases == {0}, "parameters: fixed mode gives segment case 0")
        Delete(reader)
        info = stm_info(a, stm)
        check(info is not None and {s["codec"] for s in info["segments"]} == {2} and
              info["params"].get("quant_bits") == 12 and info["params"].get("mode") == 0,
              "parameters: codec 2, quant_bits 12, mode 0 in the file")

    # The trajectory codec's parameters reach the file too.
    stm = os.path.join(a.tmp, "sheet_params_libstm.stm")
    res = run_pvd2stm(a, pvd, stm, "--mode", "adaptive", "--target-kg", "1.5",
                      "--target-sted", "0.02", "--max-error", "0.004", "--max-error-rel", "0.01")
    check(res.returncode == 0, "libstm parameters: pvd2stm succeeds %s" % res.stderr[-400:])
    if res.returncode == 0:
        report = json.loads(res.stdout[res.stdout.index("{"):])
        info = stm_info(a, stm)
        params = info["params"] if info else {}
        check(params.get("codec") == 3 and params.get("mode") == 1 and
              params.get("target_kg") == 1.5 and params.get("target_sted") == 0.02 and
              params.get("max_error") == 0.004 and params.get("max_error_rel") == 0.01,
              "libstm parameters: codec 3, mode 1, the targets and bounds in the file (%s)"
              % {k: params.get(k) for k in ("codec", "mode", "target_kg", "target_sted",
                                            "max_error", "max_error_rel")})
        check(report["max_error"] <= 0.004, "libstm parameters: --max-error 0.004 wins (max error %g)"
              % report["max_error"])

    float64_series(a, frames, times, faces)
    field_arrays(a)
    field_rms(a)
    synthetic_arrays(a)
    voxel_cells(a)

    # Changing connectivity: step 5 loses a face.
    bad = os.path.join(a.tmp, "changing.pvd")
    bad_stm = os.path.join(a.tmp, "changing.stm")
    if os.path.exists(bad_stm):
        os.remove(bad_stm)
    anim2pvd.write_series(frames[:5], times[:5], faces, os.path.join(a.tmp, "changing_a.pvd"))
    anim2pvd.write_series(frames[5:10], times[5:10], faces[:-1], os.path.join(a.tmp, "changing_b.pvd"))
    files = ["changing_a/changing_a_%06d.vtu" % i for i in range(5)] + \
            ["changing_b/changing_b_%06d.vtu" % i for i in range(5)]
    pvd2stm.write_pvd(bad, times[:10], files)
    res = run_pvd2stm(a, bad, bad_stm)
    check(res.returncode != 0, "changing connectivity: pvd2stm fails")
    check("connectivity changes at time step 5" in res.stderr,
          "changing connectivity: the error names the step (%s)"
          % [l for l in res.stderr.splitlines() if "connectivity" in l][:1])
    check(not os.path.exists(bad_stm) and not glob.glob(bad_stm + "*.partial"),
          "changing connectivity: no output file left")

    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
