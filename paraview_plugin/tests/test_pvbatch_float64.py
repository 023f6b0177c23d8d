"""pvbatch test (run under xvfb-run) of issue 14 in ParaView: a float64 series far from
the origin keeps its precision and its type through the plugin's writer and reader,
and the file's recorded figures reach the reader's field data.

A tube 1.8 units tall standing near (5e5, 4e6, 0) (where float32 spacing is 0.03 and
0.25), swaying and walking for 48 frames, double points, as a .pvd of .vtu files:

- saved with MaxError 1e-3: read back as VTK_DOUBLE points, every coordinate within
  1e-3 (measured here against the series in memory), STM_max_error covers the
  measured error and stays within the bound, STM_missed_targets 0;
- saved with the defaults (KG target 0.5 %, motion target 5 %): VTK_DOUBLE, the KG and
  motion errors computed here with numpy (KG: 100 ||A - A'|| / ||A - E(A)||, E(A) each
  frame's centroid) within their targets, STM_KG_percent and STM_motion_percent equal
  to them within 1e-6 relative;
- the same tube at the origin in float32: read back as VTK_FLOAT, STM_input_precision
  32, KG within target;
- the original frame and the decoded frame rendered alike to PNG: both cover part of
  the image with several colours, and they agree (same covered pixels within 1 % of
  the image, mean colour difference small).
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import anim2pvd  # noqa: E402  (build, write_series)

from paraview.simple import (ColorBy, Delete, GetActiveViewOrCreate, Hide,  # noqa: E402
                             LoadPlugin, OpenDataFile, PVDReader, Render, SaveData,
                             SaveScreenshot, Show)
from vtkmodules.util import numpy_support  # noqa: E402
from vtkmodules.vtkCommonCore import VTK_DOUBLE, VTK_FLOAT  # noqa: E402
from vtkmodules.vtkIOImage import vtkPNGReader  # noqa: E402

failures = []
ORIGIN = np.array([5e5, 4e6, 0.0])
BOUND = 1e-3


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    sys.stdout.flush()
    if not cond:
        failures.append(what)


def tube(nt=24, nz=31, frames=48):
    """Frames [F, V, 3] (float64, relative to ORIGIN) and triangles of a tube of radius
    0.2 and height 1.8 that sways (more at the top), twists and walks along x."""
    theta = np.linspace(0, 2 * np.pi, nt, endpoint=False)
    z = np.linspace(0, 1.8, nz)
    th, zz = np.meshgrid(theta, z)
    th, zz = th.ravel(), zz.ravel()
    out = np.zeros((frames, th.size, 3))
    for f in range(frames):
        s = 2 * np.pi * f / frames
        h = zz / 1.8
        twist = th + 0.3 * np.sin(s) * h
        r = 0.2 * (1 + 0.15 * np.sin(3 * h * np.pi + s))
        out[f, :, 0] = r * np.cos(twist) + 0.25 * np.sin(s) * h * h + 0.02 * f
        out[f, :, 1] = r * np.sin(twist) + 0.1 * np.cos(2 * s) * h
        out[f, :, 2] = zz * (1 + 0.03 * np.sin(2 * s))
    faces = []
    for j in range(nz - 1):
        for i in range(nt):
            a, b = j * nt + i, j * nt + (i + 1) % nt
            faces.append([a, b, b + nt])
            faces.append([a, b + nt, a + nt])
    return out, faces


def kg_percent(a, b):
    centred = a - a.mean(axis=1, keepdims=True)
    return 100.0 * np.linalg.norm(a - b) / np.linalg.norm(centred)


def motion_percent(a, b):
    da, db = a - a[0], b - b[0]
    return 100.0 * np.linalg.norm(da - db) / np.linalg.norm(da)


def read_back(path):
    """Frames, point data types and the field data of the last frame of a .stm read
    with the plugin's reader."""
    r = OpenDataFile(path)
    check(r is not None and r.GetXMLName() == "STMReader", "%s opens with STMReader" % path)
    frames, types, fields = [], set(), {}
    for t in r.TimestepValues:
        r.UpdatePipeline(t)
        data = r.GetClientSideObject().GetOutputDataObject(0)
        types.add(data.GetPoints().GetDataType())
        frames.append(numpy_support.vtk_to_numpy(data.GetPoints().GetData()).astype(np.float64))
        fd = data.GetFieldData()
        fields = {fd.GetArrayName(i): fd.GetArray(i).GetTuple1(0)
                  for i in range(fd.GetNumberOfArrays())}
    Delete(r)
    return np.stack(frames), types, fields


def save(pvd, stm, **props):
    if os.path.exists(stm):
        os.remove(stm)
    src = PVDReader(FileName=pvd)
    SaveData(stm, proxy=src, **props)
    Delete(src)
    check(os.path.isfile(stm), "%s written (%s)" % (os.path.basename(stm), props or "defaults"))


def rel_diff(x, y):
    return abs(x - y) / max(abs(y), 1e-300)


def read_png(path):
    r = vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    px = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars())
    return px.reshape(h, w, -1)[:, :, :3].astype(np.int32)


def render(a, shots):
    """Each (proxy, time, name) rendered alike (same camera, colour) to a PNG."""
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [400, 400]
    view.OrientationAxesVisibility = 0
    view.UseColorPaletteForBackground = 0
    view.Background = [0.1, 0.1, 0.15]
    images = []
    for src, t, name in shots:
        d = Show(src, view)
        d.ColorArrayName = ["POINTS", ""]  # solid colour: the .pvd has no stm_group
        d.AmbientColor = d.DiffuseColor = [0.9, 0.6, 0.3]
        view.ViewTime = t
        Render(view)  # the first render resets the camera: set it afterwards
        c = ORIGIN + np.array([0.3, 0.0, 0.9])
        view.CameraFocalPoint = list(c)
        view.CameraPosition = list(c + np.array([3.0, -4.0, 1.5]))
        view.CameraViewUp = [0, 0, 1]
        Render(view)
        path = os.path.join(a.tmp, "f64_render_%s.png" % name)
        if os.path.exists(path):
            os.remove(path)
        SaveScreenshot(path, view, ImageResolution=[400, 400])
        images.append(read_png(path))
        Hide(src, view)
    return images


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--tmp", required=True)
    a = p.parse_args()
    os.makedirs(a.tmp, exist_ok=True)
    LoadPlugin(a.plugin, remote=False)

    rel, faces = tube()
    far = rel + ORIGIN  # float64: exact to ~1e-9 at 4e6
    times = [0.1 * f for f in range(len(far))]
    pvd64 = os.path.join(a.tmp, "f64_tube.pvd")
    anim2pvd.write_series(far, times, faces, pvd64, dtype=np.float64)
    pvd32 = os.path.join(a.tmp, "f32_tube.pvd")
    near32 = rel.astype(np.float32)
    anim2pvd.write_series(near32, times, faces, pvd32, dtype=np.float32)
    print("tube: %d vertices, %d triangles, %d frames near %s"
          % (far.shape[1], len(faces), far.shape[0], ORIGIN))

    # (1) The error bound, in double far from the origin.
    stm_b = os.path.join(a.tmp, "f64_bound.stm")
    save(pvd64, stm_b, MaxError=BOUND)
    dec, types, fd = read_back(stm_b)
    check(types == {VTK_DOUBLE}, "bound: points are VTK_DOUBLE (%s)" % sorted(types))
    err = float(np.abs(dec - far).max())
    check(0 < err <= BOUND, "bound: every coordinate within %g (max error %.3g)" % (BOUND, err))
    check(fd.get("STM_input_precision") == 64, "bound: STM_input_precision 64")
    check(fd.get("STM_stats_recorded") == 1, "bound: STM_stats_recorded 1")
    rec = fd.get("STM_max_error", float("nan"))
    check(err * (1 - 1e-6) <= rec <= BOUND,
          "bound: STM_max_error %.6g covers the measured %.6g, within the bound" % (rec, err))
    check(fd.get("STM_missed_targets") == 0, "bound: STM_missed_targets 0")
    check(fd.get("STM_segment_max_error", float("inf")) <= rec,
          "bound: STM_segment_max_error %.6g <= the file's" % fd.get("STM_segment_max_error", -1))
    # What float32 would have done: the same file cannot be that precise in float.
    f32_err = float(np.abs(far.astype(np.float32).astype(np.float64) - far).max())
    print("     (rounding the input to float32 alone errs by %.3g)" % f32_err)

    # (2) The default KG target (and motion target), in double far from the origin.
    stm_k = os.path.join(a.tmp, "f64_kg.stm")
    save(pvd64, stm_k)
    dec, types, fd = read_back(stm_k)
    check(types == {VTK_DOUBLE}, "kg: points are VTK_DOUBLE (%s)" % sorted(types))
    kg, mo = kg_percent(far, dec), motion_percent(far, dec)
    check(0 < kg <= 0.5 * (1 + 1e-9), "kg: KG %.6g %% within the 0.5 %% target" % kg)
    check(mo <= 5.0 * (1 + 1e-9), "kg: motion error %.6g %% within the 5 %% target" % mo)
    rkg, rmo = fd.get("STM_KG_percent", float("nan")), fd.get("STM_motion_percent", float("nan"))
    check(rel_diff(rkg, kg) <= 1e-6,
          "kg: STM_KG_percent %.9g equals numpy's %.9g (rel %.2g)" % (rkg, kg, rel_diff(rkg, kg)))
    check(rel_diff(rmo, mo) <= 1e-6,
          "kg: STM_motion_percent %.9g equals numpy's %.9g (rel %.2g)" % (rmo, mo, rel_diff(rmo, mo)))
    check(fd.get("STM_missed_targets") == 0, "kg: STM_missed_targets 0")
    check(fd.get("STM_max_error", -1) >= float(np.abs(dec - far).max()) * (1 - 1e-6),
          "kg: STM_max_error %.6g covers the measured %.6g"
          % (fd.get("STM_max_error", -1), float(np.abs(dec - far).max())))
    for name in ("STM_segment_KG_percent", "STM_segment_motion_percent",
                 "STM_segment_missed_targets"):
        check(name in fd, "kg: field data %s present" % name)

    # (3) float32 input stays float32.
    stm_f = os.path.join(a.tmp, "f32_kg.stm")
    save(pvd32, stm_f)
    dec32, types, fd = read_back(stm_f)
    check(types == {VTK_FLOAT}, "f32: points are VTK_FLOAT (%s)" % sorted(types))
    check(fd.get("STM_input_precision") == 32, "f32: STM_input_precision 32")
    kg32 = kg_percent(near32.astype(np.float64), dec32)
    check(0 < kg32 <= 0.5 * (1 + 1e-6), "f32: KG %.6g %% within the 0.5 %% target" % kg32)
    check(rel_diff(fd.get("STM_KG_percent", float("nan")), kg32) <= 1e-6,
          "f32: STM_KG_percent %.9g equals numpy's %.9g" % (fd.get("STM_KG_percent", -1), kg32))

    # (4) Rendering: the original frame and the decoded one look alike, and unlike
    # another frame (so that the comparison can fail).
    frame = 30
    orig_src, dec_src = PVDReader(FileName=pvd64), OpenDataFile(stm_k)
    tv = list(dec_src.TimestepValues)
    orig, decd, other = render(a, [(orig_src, tv[frame], "original"),
                                   (dec_src, tv[frame], "decoded"),
                                   (dec_src, tv[0], "decoded_frame0")])
    masks = []
    for name, img in (("original", orig), ("decoded", decd), ("decoded frame 0", other)):
        mask = np.any(img != img[0, 0], axis=2)
        colours = len(np.unique(img.reshape(-1, 3), axis=0))
        check(0.03 < mask.mean() < 0.8 and colours > 8,
              "render %s: %.1f %% of the pixels covered, %d colours"
              % (name, 100 * mask.mean(), colours))
        masks.append(mask)
    xor = float(np.mean(masks[0] != masks[1]))
    diff = float(np.abs(orig - decd).mean())
    check(xor < 0.01, "render frame %d: covered pixels of original and decoded differ in "
          "%.2f %% of the image" % (frame, 100 * xor))
    check(diff < 3.0, "render frame %d: mean colour difference %.2f (of 255)" % (frame, diff))
    xor0 = float(np.mean(masks[0] != masks[2]))
    check(xor0 > 0.01, "render: frame 0 differs from frame %d in %.2f %% of the image "
          "(the comparison discriminates)" % (frame, 100 * xor0))

    print("%d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    rc = main()
    # As test_pvbatch_render.py: skip the interpreter's teardown under Xvfb's GLX.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)
