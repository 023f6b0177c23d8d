"""pvbatch test (run under xvfb-run): a .stm file opened through the plugin renders
two time steps to PNG; the images are not blank and differ."""
import argparse
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import anim2pvd  # noqa: E402  (write_sheet)

from paraview.simple import (ColorBy, GetActiveViewOrCreate, LoadPlugin,  # noqa: E402
                             OpenDataFile, Render, SaveScreenshot, Show)
from vtkmodules.util import numpy_support  # noqa: E402
from vtkmodules.vtkIOImage import vtkPNGReader  # noqa: E402


def read_png(path):
    r = vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    px = numpy_support.vtk_to_numpy(img.GetPointData().GetScalars())
    return px.reshape(h, w, -1)[:, :, :3].astype(np.int32)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--stm", required=True)
    p.add_argument("--tmp", required=True)
    a = p.parse_args()
    os.makedirs(a.tmp, exist_ok=True)
    obj, pc2 = os.path.join(a.tmp, "render.obj"), os.path.join(a.tmp, "render.pc2")
    anim2pvd.write_sheet(obj, pc2, nx=40, ny=30, frames=40, start=0.0, rate=1.0)
    stm = os.path.join(a.tmp, "render.stm")
    subprocess.run([a.stm, "encode", "--mesh", obj, pc2, "-o", stm], check=True,
                   stdout=subprocess.DEVNULL)

    LoadPlugin(a.plugin, remote=False)
    reader = OpenDataFile(stm)
    assert reader.GetXMLName() == "STMReader", reader.GetXMLName()
    times = list(reader.TimestepValues)
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [400, 300]
    view.OrientationAxesVisibility = 0
    view.Background = [0.1, 0.1, 0.15]
    display = Show(reader, view)
    ColorBy(display, ("POINTS", "stm_group"))
    view.CameraPosition = [0.5, -1.6, 1.2]
    view.CameraFocalPoint = [0.5, 0.5, 0.0]
    view.CameraViewUp = [0, 0, 1]

    images = []
    for i, t in enumerate((times[0], times[len(times) // 2])):
        view.ViewTime = t
        Render(view)
        path = os.path.join(a.tmp, "render_%d.png" % i)
        if os.path.exists(path):
            os.remove(path)
        SaveScreenshot(path, view, ImageResolution=[400, 300])
        images.append(read_png(path))

    failures = 0
    for i, img in enumerate(images):
        background = img[0, 0]
        covered = np.mean(np.any(img != background, axis=2))
        colours = len(np.unique(img.reshape(-1, 3), axis=0))
        ok = covered > 0.05 and colours > 8
        print("%s image %d: %.1f %% of the pixels covered, %d colours"
              % ("ok  " if ok else "FAIL", i, 100 * covered, colours))
        failures += not ok
    changed = np.mean(np.any(images[0] != images[1], axis=2))
    ok = changed > 0.01
    print("%s the two time steps differ in %.1f %% of the pixels"
          % ("ok  " if ok else "FAIL", 100 * changed))
    failures += not ok
    return 1 if failures else 0


if __name__ == "__main__":
    rc = main()
    # The images are written and checked.  Skip the interpreter's teardown: with
    # Xvfb's GLX, destroying ParaView's render window at exit can fail with
    # GLXBadContext and turn a passed test into a crash.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(rc)
