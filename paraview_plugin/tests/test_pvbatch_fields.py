"""Issue 15 in ParaView (run by `xvfb-run -a pvbatch`): point and cell arrays through
the plugin's proxies, as a script uses them.

- A synthetic hexahedral series (.pvd of .vtu, 12 steps) with point arrays of float64
  (3 components), float32, int32, uint8, int64 and cell arrays of float64 (6
  components), int16, uint32 is saved with SaveData (the STM writer) and opened with
  OpenDataFile: the reader's PointArrayStatus / CellArrayStatus list every array,
  every array comes back with its name, numpy dtype and components, bit for bit at
  every step; with ArrayErrorRel X every float value stays within X times its array's
  range in step 0, integers exact; deselected arrays are absent from the output.
- DropArrayNames leaves the named array out; a string array fails SaveData with a
  message naming it, and no file is left.
- The beam (CalculiX, ../shared/data/fields/beam, when present) is saved with its
  arrays and a decoded step is rendered coloured by the stress magnitude next to the
  original: the two images agree (--images keeps them for a person to look at).
"""

import argparse
import os
import shutil
import sys

import numpy as np

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    sys.stdout.flush()
    if not ok:
        failures.append(what)


def make_series(folder, steps=12, with_string=False):
    """A bending hexahedral bar with arrays of several dtypes, as .pvd + .vtu."""
    from vtkmodules.util import numpy_support as ns
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid, VTK_HEXAHEDRON
    from vtkmodules.vtkCommonCore import vtkPoints, vtkStringArray
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter
    os.makedirs(folder, exist_ok=True)
    nx, ny, nz = 9, 4, 3
    idx = lambda i, j, k: i + nx * (j + ny * k)
    rest = np.array([[i * 0.5, j * 0.25, k * 0.25] for k in range(nz) for j in range(ny)
                     for i in range(nx)], np.float64)
    cells = []
    for k in range(nz - 1):
        for j in range(ny - 1):
            for i in range(nx - 1):
                cells.append([idx(i, j, k), idx(i + 1, j, k), idx(i + 1, j + 1, k),
                              idx(i, j + 1, k), idx(i, j, k + 1), idx(i + 1, j, k + 1),
                              idx(i + 1, j + 1, k + 1), idx(i, j + 1, k + 1)])
    V, C = len(rest), len(cells)
    entries = []
    for s in range(steps):
        a = 0.05 * s
        x = rest.copy()
        x[:, 2] += a * (rest[:, 0] / 4.0) ** 2
        x[:, 1] += 0.01 * s * np.sin(rest[:, 0])
        g = vtkUnstructuredGrid()
        pts = vtkPoints()
        pts.SetData(ns.numpy_to_vtk(x, deep=1))
        g.SetPoints(pts)
        for c in cells:
            g.InsertNextCell(VTK_HEXAHEDRON, 8, c)
        arrays = {
            ("point", "U"): x - rest,
            ("point", "T"): (300 + 10 * np.sin(rest[:, 0] + 0.3 * s)).astype(np.float32),
            ("point", "node"): np.arange(V, dtype=np.int32) * 7 - 50,
            ("point", "tag"): ((np.arange(V) + s) % 256).astype(np.uint8),
            ("point", "big"): (np.arange(V, dtype=np.int64) << 35) - s,
            ("cell", "S"): np.stack([1e5 * np.cos(0.2 * np.arange(C) + k + 0.1 * s)
                                     for k in range(6)], axis=1),
            ("cell", "mat"): (np.arange(C) % 3 - 1).astype(np.int16),
            ("cell", "cnt"): (4000000000 - np.arange(C) * 3 - s).astype(np.uint32),
        }
        for (assoc, name), values in arrays.items():
            arr = ns.numpy_to_vtk(np.ascontiguousarray(values), deep=1)
            arr.SetName(name)
            (g.GetPointData() if assoc == "point" else g.GetCellData()).AddArray(arr)
        if with_string:
            sa = vtkStringArray()
            sa.SetName("label")
            for i in range(V):
                sa.InsertNextValue("p%d" % i)
            g.GetPointData().AddArray(sa)
        w = vtkXMLUnstructuredGridWriter()
        name = "bar_%03d.vtu" % s
        w.SetFileName(os.path.join(folder, name))
        w.SetInputData(g)
        w.Write()
        entries.append('<DataSet timestep="%g" part="0" file="%s"/>' % (0.5 * s, name))
    pvd = os.path.join(folder, "bar.pvd")
    with open(pvd, "w") as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">'
                "<Collection>%s</Collection></VTKFile>\n" % "".join(entries))
    return pvd


def arrays_at(proxy, t):
    """{(assoc, name): numpy array} of the proxy's output at time t."""
    from vtkmodules.util import numpy_support as ns
    proxy.UpdatePipeline(t)
    d = proxy.GetClientSideObject().GetOutputDataObject(0)
    out = {}
    for assoc, attrs in (("point", d.GetPointData()), ("cell", d.GetCellData())):
        for i in range(attrs.GetNumberOfArrays()):
            a = attrs.GetArray(i)
            if a is None or a.GetName() in ("stm_group", "vtkGhostType"):
                continue
            out[(assoc, a.GetName())] = ns.vtk_to_numpy(a).copy()
    return out, d


class Messages:
    """Collects VTK's error and warning text (vtkStringOutputWindow)."""

    def __init__(self):
        from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
        self.previous = vtkOutputWindow.GetInstance()
        self.window = vtkStringOutputWindow()
        vtkOutputWindow.SetInstance(self.window)

    def text(self):
        return self.window.GetOutput()

    def close(self):
        from vtkmodules.vtkCommonCore import vtkOutputWindow
        vtkOutputWindow.SetInstance(self.previous)


def test_synthetic(a):
    from paraview.simple import Delete, OpenDataFile, PVDReader, SaveData
    folder = os.path.join(a.tmp, "fields_bar")
    shutil.rmtree(folder, ignore_errors=True)
    pvd = make_series(folder)
    src = PVDReader(FileName=pvd)
    times = list(src.TimestepValues)
    check(len(times) == 12, "synthetic series: 12 time steps (%d)" % len(times))
    want = [arrays_at(src, t)[0] for t in times]
    check(len(want[0]) == 8, "synthetic series: 8 arrays in the .pvd (%s)" % sorted(want[0]))

    exact = os.path.join(a.tmp, "fields_bar_exact.stm")
    SaveData(exact, proxy=src)
    check(os.path.exists(exact), "SaveData with the arrays writes %s" % exact)
    if not os.path.exists(exact):
        return
    r = OpenDataFile(exact)
    r.UpdatePipelineInformation()
    point_names = list(r.GetProperty("PointArrayInfo")[::2])
    cell_names = list(r.GetProperty("CellArrayInfo")[::2])
    check(point_names == ["U", "T", "node", "tag", "big"] and cell_names == ["S", "mat", "cnt"],
          "reader: PointArrayInfo / CellArrayInfo list the file's arrays (%s, %s)"
          % (point_names, cell_names))
    check(sorted(r.PointArrayStatus) == sorted(point_names),
          "reader: every point array selected by default (%s)" % list(r.PointArrayStatus))
    bad = []
    for t, w in zip(times, want):
        got, _ = arrays_at(r, t)
        for key, values in w.items():
            g = got.get(key)
            if g is None or g.dtype != values.dtype or g.shape != values.shape or \
                    g.tobytes() != values.tobytes():
                bad.append((t, key, None if g is None else (g.dtype, g.shape)))
    check(not bad, "exact: every array at every step bit for bit, numpy dtype and "
          "components kept (%s)" % bad[:4])

    # Selection through the proxy.
    r.PointArrayStatus = ["T"]
    r.CellArrayStatus = []
    got, d = arrays_at(r, times[3])
    check(sorted(got) == [("point", "T")],
          "reader: PointArrayStatus ['T'], CellArrayStatus [] give T only (%s)" % sorted(got))
    check(d.GetFieldData().GetArray("STM_point_T_bytes") is not None and
          d.GetFieldData().GetArray("STM_point_U_bytes") is None,
          "reader: field data STM_point_T_bytes for the selected array only")
    r.CellArrayStatus = ["mat"]
    got, _ = arrays_at(r, times[3])
    check(sorted(got) == [("cell", "mat"), ("point", "T")], "reader: selecting mat brings it (%s)"
          % sorted(got))
    Delete(r)

    # Bounded.
    rel = 1e-4
    bounded = os.path.join(a.tmp, "fields_bar_bounded.stm")
    SaveData(bounded, proxy=src, ArrayErrorRel=rel)
    check(os.path.exists(bounded), "SaveData with ArrayErrorRel %g writes a file" % rel)
    if os.path.exists(bounded):
        r = OpenDataFile(bounded)
        bound = {k: (rel * (np.nanmax(v) - np.nanmin(v)) if v.dtype.kind == "f" else 0.0)
                 for k, v in want[0].items()}
        worst = {}
        for t, w in zip(times, want):
            got, d = arrays_at(r, t)
            for key, values in w.items():
                g = got[key]
                err = float(np.max(np.abs(g.astype(np.float64) - values.astype(np.float64))))
                worst[key] = max(worst.get(key, 0.0), err)
        over = {k: (worst[k], bound[k]) for k in worst if worst[k] > bound[k] * (1 + 1e-12)}
        check(not over, "bounded: every float value within %g of its array's step-0 range, "
              "integers exact (worst/bound %s)" % (rel, {k[1]: "%.3g/%.3g" % (worst[k], bound[k])
                                                          for k in worst}))
        s_bound = d.GetFieldData().GetArray("STM_cell_S_bound").GetValue(0)
        check(0 < s_bound <= bound[("cell", "S")] * (1 + 1e-9),
              "bounded: STM_cell_S_bound %g in (0, %g]" % (s_bound, bound[("cell", "S")]))
        Delete(r)

    # The first pass through the proxy: ranges over the series, a per-array bound, and
    # the arrays that never change stored once.
    series = os.path.join(a.tmp, "fields_bar_series.stm")
    SaveData(series, proxy=src, ArrayErrorRel=rel, ArrayRangeOfAllSteps=1, ArrayBounds="T=0",
             DetectStaticArrays=1)
    check(os.path.exists(series), "SaveData with ArrayRangeOfAllSteps, ArrayBounds, "
          "DetectStaticArrays writes a file")
    if os.path.exists(series):
        r = OpenDataFile(series)
        whole = {k: max(np.nanmax(w[k]) for w in want) - min(np.nanmin(w[k]) for w in want)
                 for k in want[0] if want[0][k].dtype.kind == "f"}
        addresses, worst, keep = {}, {}, []
        for t, w in zip(times, want):
            got, d = arrays_at(r, t)
            for key, values in w.items():
                err = float(np.max(np.abs(got[key].astype(np.float64) - values.astype(np.float64))))
                worst[key] = max(worst.get(key, 0.0), err)
            attrs = (("point", d.GetPointData()), ("cell", d.GetCellData()))
            for assoc, at in attrs:
                for i in range(at.GetNumberOfArrays()):
                    keep.append(at.GetArray(i))  # held, so that no address is reused
                    addresses.setdefault((assoc, at.GetArray(i).GetName()), set()).add(
                        at.GetArray(i).GetAddressAsString("vtkDataArray"))
            fd = d.GetFieldData()
        limits = {k: (rel * whole[k] if k in whole and k != ("point", "T") else 0.0) for k in worst}
        check(all(worst[k] <= limits[k] * (1 + 1e-12) for k in worst) and
              fd.GetArray("STM_point_U_bound").GetValue(0) > 0 and
              fd.GetArray("STM_point_T_bound").GetValue(0) == 0,
              "series ranges: U bounded by %g of its range over all steps (0 at step 0), T exact "
              "(ArrayBounds T=0), the rest within bound %s" % (rel, {k[1]: "%.3g/%.3g" % (worst[k], limits[k])
                                                                    for k in worst}))
        shared = sorted(k[1] for k, v in addresses.items() if len(v) == 1 and k[1] != "stm_group")
        check(shared == ["mat", "node"], "DetectStaticArrays: node and mat (the arrays that never "
              "change) are one array object at every step (%s)" % shared)
        Delete(r)

    # DropArrayNames, and a string array refused by name.
    dropped = os.path.join(a.tmp, "fields_bar_dropped.stm")
    SaveData(dropped, proxy=src, DropArrayNames="S,big")
    if os.path.exists(dropped):
        r = OpenDataFile(dropped)
        got, _ = arrays_at(r, times[0])
        check(("cell", "S") not in got and ("point", "big") not in got and len(got) == 6,
              "DropArrayNames S,big: written without them (%s)" % sorted(got))
        Delete(r)
    else:
        check(False, "DropArrayNames S,big: written")
    Delete(src)

    sfolder = os.path.join(a.tmp, "fields_bar_string")
    shutil.rmtree(sfolder, ignore_errors=True)
    spvd = make_series(sfolder, steps=3, with_string=True)
    ssrc = PVDReader(FileName=spvd)
    refused = os.path.join(a.tmp, "fields_bar_refused.stm")
    if os.path.exists(refused):
        os.remove(refused)
    m = Messages()
    SaveData(refused, proxy=ssrc)
    text = m.text()
    m.close()
    check(not os.path.exists(refused) and
          "point array label (string, 1 component)" in text and "DropArrayNames=label" in text,
          "a string array fails SaveData, naming it and DropArrayNames, no file (%s)"
          % text[-400:].replace("\n", " "))
    SaveData(refused, proxy=ssrc, DropArrayNames="label")
    check(os.path.exists(refused), "...and is written with DropArrayNames=label")
    os.remove(refused)

    # What a script that must know does, since SaveData ignores the writer's failure:
    # the writer proxy's LastWriteOK and LastWriteError (issue 15 item 7).
    from paraview.simple import CreateWriter
    w = CreateWriter(refused, ssrc)
    w.UpdatePropertyInformation()
    before = w.GetProperty("LastWriteOK").GetData()
    m = Messages()  # the expected error, kept out of the log
    w.UpdatePipeline()
    m.close()
    w.UpdatePropertyInformation()
    ok, err = w.GetProperty("LastWriteOK").GetData(), w.GetProperty("LastWriteError").GetData()
    check(before == -1 and ok == 0 and "point array label (string, 1 component)" in err and
          not os.path.exists(refused),
          "the writer proxy says the write failed and why: LastWriteOK %s -> %s, LastWriteError "
          "%r, no file" % (before, ok, err[:160]))
    w.DropArrayNames = "label"
    w.UpdatePipeline()
    w.UpdatePropertyInformation()
    ok, err = w.GetProperty("LastWriteOK").GetData(), w.GetProperty("LastWriteError").GetData()
    frames = w.GetProperty("FramesWritten").GetData()
    report = w.GetProperty("StoredArraysReport").GetData()
    kg = w.GetProperty("LastKGPercent").GetData()
    check(ok == 1 and err == "" and frames == 3 and os.path.exists(refused) and
          "T" in report and 0 <= kg <= 0.5,
          "...and that it succeeded, with DropArrayNames=label: LastWriteOK %s, error %r, "
          "FramesWritten %s, KG %s %%, arrays %r" % (ok, err, frames, kg, report[:200]))
    Delete(w)
    Delete(ssrc)


def render(proxy, t, png, array, title, rng):
    from paraview.simple import (ColorBy, CreateRenderView, Delete, GetDisplayProperties,
                                 Render, SaveScreenshot, Show, Text)
    view = CreateRenderView()
    view.ViewSize = [640, 360]
    view.OrientationAxesVisibility = 0
    view.Background = [1, 1, 1]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    view.ViewTime = t
    disp = Show(proxy, view)
    ColorBy(disp, ("POINTS", array, "Magnitude"))
    lut = disp.LookupTable
    lut.RescaleTransferFunction(rng[0], rng[1])
    label = Text(Text=title)
    td = Show(label, view)
    td.Color = [0, 0, 0]
    Render(view)  # the first render resets the camera: set it after
    view.CameraPosition = [50, -260, 120]
    view.CameraFocalPoint = [50, 5, 5]
    view.CameraViewUp = [0, 0, 1]
    view.ResetCamera()
    view.GetActiveCamera().Dolly(1.45)
    Render(view)
    SaveScreenshot(png, view, ImageResolution=[640, 360])
    Delete(view)


def test_beam(a):
    from paraview.simple import Delete, OpenDataFile, PVDReader, SaveData
    beam = os.path.join(a.data, "fields", "beam", "beam.pvd")
    if not os.path.isfile(beam):
        print("beam: no shared data, skipped")
        return
    src = PVDReader(FileName=beam)
    times = list(src.TimestepValues)
    out = os.path.join(a.tmp, "fields_beam.stm")
    # Positions within 1e-5 of the diagonal, so that the images compare the arrays
    # (the default KG 0.5 % visibly ripples the faces of this thin beam).
    SaveData(out, proxy=src, MaxErrorRel=1e-5)
    check(os.path.exists(out), "beam: SaveData stores it with its arrays")
    if not os.path.exists(out):
        return
    r = OpenDataFile(out)
    t = times[len(times) // 2]
    want, _ = arrays_at(src, t)
    got, _ = arrays_at(r, t)
    check(sorted(got) == sorted(want) and all(got[k].tobytes() == want[k].tobytes() for k in want),
          "beam: every array (%s) of step %g comes back bit for bit" % (sorted(k[1] for k in want), t))
    pv = os.path.getsize(beam) + sum(os.path.getsize(os.path.join(os.path.dirname(beam), f))
                                      for f in os.listdir(os.path.dirname(beam)) if f.endswith(".vtu"))
    print("     beam: .pvd + .vtu %d bytes, .stm with every array exact %d bytes"
          % (pv, os.path.getsize(out)))
    # Rendered next to the original, coloured by the stress magnitude.
    from vtkmodules.vtkIOImage import vtkPNGReader
    from vtkmodules.util import numpy_support as ns
    imgs = []
    mag = np.linalg.norm(want[("point", "S")], axis=1)
    rng = (float(mag.min()), float(mag.max()))
    for proxy, name in ((src, "original"), (r, "decoded")):
        png = os.path.join(a.images or a.tmp, "fields_beam_%s.png" % name)
        render(proxy, t, png, "S", "beam t = %g, |S|, %s" % (t, name), rng)
        rd = vtkPNGReader()
        rd.SetFileName(png)
        rd.Update()
        im = rd.GetOutput()
        w, h, _ = im.GetDimensions()
        imgs.append(ns.vtk_to_numpy(im.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3]
                    .astype(np.int32))
    # The title text differs ("original" / "decoded"): compare below it.
    o, d = imgs[0][:-60], imgs[1][:-60]
    covered = np.mean(np.any(o < 245, axis=2))
    colours = len(np.unique(o.reshape(-1, 3), axis=0))
    differ = np.mean(np.any(np.abs(o - d) > 8, axis=2))
    check(covered > 0.03 and colours > 8, "beam render: the original covers %.1f %% with %d colours"
          % (100 * covered, colours))
    check(differ < 0.005, "beam render: decoded and original differ in %.3f %% of the pixels"
          % (100 * differ))
    Delete(r)
    Delete(src)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--tmp", required=True)
    p.add_argument("--data", default="")
    p.add_argument("--images", help="a folder to keep the beam's rendered images in")
    a = p.parse_args()
    from paraview.simple import LoadPlugin
    LoadPlugin(a.plugin, remote=False)
    os.makedirs(a.tmp, exist_ok=True)
    if a.images:
        os.makedirs(a.images, exist_ok=True)
    test_synthetic(a)
    test_beam(a)
    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    rc = main()
    sys.stdout.flush()
    os._exit(rc)  # pvbatch: leave with the status, not through MPI's finalizer
