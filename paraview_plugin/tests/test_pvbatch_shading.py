"""pvbatch test (run under xvfb-run), issue 17: what the eye sees.  Frame 100 of samba
(the captured dancer of ../shared/data) is rendered with smooth shading as the
original and as read through the plugin from .stm files written by `stm encode` at the
default (libstm's visual default) and at --target-kg 0.5 (0.5.0's default).  The
default's image must be close to the original's and clearly closer than 0.5.0's.

Measured when written (the body covering 30 % of a 600 x 700 image): pixels of the
body more than 16/255 off the original, 1.90 % at the default against 9.59 % at KG
0.5 %; mean difference 2.1 against 7.5 of 255.  Exit 77 (skipped) without the shared
data."""
import argparse
import os
import subprocess
import sys

import numpy as np

from paraview import servermanager
from paraview.simple import (ExtractSurface, GenerateSurfaceNormals,  # noqa: E402
                             GetActiveViewOrCreate, Hide, LoadPlugin, OpenDataFile, Render,
                             SaveScreenshot, Show, TrivialProducer)
from vtkmodules.util import numpy_support  # noqa: E402
from vtkmodules.vtkCommonCore import vtkPoints  # noqa: E402
from vtkmodules.vtkIOImage import vtkPNGReader  # noqa: E402

FRAME = 100
SIZE = [600, 700]


def read_png(path):
    r = vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    px = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars())
    return px.reshape(h, w, -1)[:, :, :3].astype(np.float64).mean(axis=2)


def pc2_frame(path, frame):
    """One frame of a PC2 point cache (header: 'POINTCACHE2\\0', version, points,
    start, rate, samples; then float32 [samples, points, 3])."""
    with open(path, "rb") as f:
        head = f.read(32)
        assert head[:12] == b"POINTCACHE2\0", path
        points = int(np.frombuffer(head[16:20], "<i4")[0])
        f.seek(32 + frame * points * 12)
        return np.frombuffer(f.read(points * 12), "<f4").reshape(points, 3)


def render(source, path):
    """The surface of `source` with smooth shading, the camera fitted to it (the
    reader gives an unstructured grid: its surface first)."""
    normals = GenerateSurfaceNormals(Input=ExtractSurface(Input=source))
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = SIZE
    view.OrientationAxesVisibility = 0
    view.Background = [1, 1, 1]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    display = Show(normals, view)
    display.ColorArrayName = ["POINTS", ""]
    display.DiffuseColor = [0.8, 0.8, 0.85]
    display.Specular = 0.5
    Render(view)
    view.ResetCamera()
    view.GetActiveCamera().Zoom(2.2)
    Render(view)
    if os.path.exists(path):
        os.remove(path)
    SaveScreenshot(path, view, ImageResolution=SIZE)
    Hide(normals, view)
    return read_png(path)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--stm", required=True)
    p.add_argument("--tmp", required=True)
    p.add_argument("--data", required=True)
    a = p.parse_args()
    obj = os.path.join(a.data, "samba", "samba.obj")
    pc2 = os.path.join(a.data, "samba", "samba.pc2")
    if not (os.path.isfile(obj) and os.path.isfile(pc2)):
        print("skipped: no %s" % pc2)
        return 77
    os.makedirs(a.tmp, exist_ok=True)
    files = {}
    for tag, args in (("default", []), ("kg05", ["--target-kg", "0.5"])):
        files[tag] = os.path.join(a.tmp, "shading_%s.stm" % tag)
        subprocess.run([a.stm, "encode", "--quiet", "--mesh", obj, pc2, "-o", files[tag]]
                       + args, check=True, stdout=subprocess.DEVNULL)

    LoadPlugin(a.plugin, remote=False)
    # The original: the rest mesh's faces with frame FRAME's points.
    rest = OpenDataFile(obj)
    rest.UpdatePipeline()
    mesh = servermanager.Fetch(rest)
    xyz = pc2_frame(pc2, FRAME)
    assert mesh.GetNumberOfPoints() == xyz.shape[0], (mesh.GetNumberOfPoints(), xyz.shape)
    pts = vtkPoints()
    pts.SetData(numpy_support.numpy_to_vtk(np.ascontiguousarray(xyz), deep=True))
    mesh.SetPoints(pts)
    original = TrivialProducer()
    original.GetClientSideObject().SetOutput(mesh)
    images = {"original": render(original, os.path.join(a.tmp, "shading_original.png"))}
    for tag, path in files.items():
        reader = OpenDataFile(path)
        assert reader.GetXMLName() == "STMReader", reader.GetXMLName()
        times = list(reader.TimestepValues)
        reader.UpdatePipeline(times[FRAME])
        view = GetActiveViewOrCreate("RenderView")
        view.ViewTime = times[FRAME]
        images[tag] = render(reader, os.path.join(a.tmp, "shading_%s.png" % tag))

    failures = 0
    ref = images["original"]
    body = ref < 250
    ok = body.mean() > 0.2
    print("%s the body covers %.1f %% of the image" % ("ok  " if ok else "FAIL",
                                                       100 * body.mean()))
    failures += not ok
    off = {}
    for tag in ("default", "kg05"):
        m = body | (images[tag] < 250)
        d = np.abs(images[tag] - ref)[m]
        off[tag] = float((d > 16).mean())
        print("     %s: %.2f %% of the body's pixels more than 16/255 off, mean %.2f/255"
              % (tag, 100 * off[tag], d.mean()))
    ok = off["default"] < 0.04
    print("%s the default looks like the original (%.2f %% < 4 %%)"
          % ("ok  " if ok else "FAIL", 100 * off["default"]))
    failures += not ok
    ok = off["kg05"] > 2 * off["default"]
    print("%s KG 0.5 %% is visibly rougher (%.2f %% > 2 x %.2f %%)"
          % ("ok  " if ok else "FAIL", 100 * off["kg05"], 100 * off["default"]))
    failures += not ok
    return 1 if failures else 0


if __name__ == "__main__":
    rc = main()
    # As test_pvbatch_render.py: skip the teardown (GLXBadContext under Xvfb).
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)
