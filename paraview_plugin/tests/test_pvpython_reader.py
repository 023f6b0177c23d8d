"""pvpython test of the STMReader plugin: it loads (LoadPlugin and PV_PLUGIN_PATH),
OpenDataFile picks vtkSTMReader for a .stm file, TimestepValues are the file's frame
times, and the points at several times equal the stm tool's decode exactly."""
import argparse
import json
import os
import shutil
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import anim2pvd  # noqa: E402  (read_pc2)

from paraview.simple import LoadPlugin, OpenDataFile, Delete  # noqa: E402
from vtkmodules.util import numpy_support  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def check_file(stm_tool, tmp, stm_path, name, sample_times):
    decoded_pc2 = os.path.join(tmp, name + "_decoded.pc2")
    subprocess.run([stm_tool, "decode", stm_path, "-o", decoded_pc2], check=True,
                   stdout=subprocess.DEVNULL)
    frames, times = anim2pvd.read_pc2(decoded_pc2)

    reader = OpenDataFile(stm_path)
    check(reader is not None and reader.GetXMLName() == "STMReader",
          "%s: OpenDataFile picks the STMReader proxy" % name)
    check(reader.GetClientSideObject().GetClassName() == "vtkSTMReader",
          "%s: the proxy's object is a vtkSTMReader" % name)
    tv = [float(t) for t in reader.TimestepValues]
    check(len(tv) == len(times), "%s: %d TimestepValues" % (name, len(times)))
    check(np.allclose(tv, times, rtol=0, atol=1e-5), "%s: TimestepValues are the frame times" % name)
    for f in sample_times:
        f = min(f, len(tv) - 1)
        reader.UpdatePipeline(tv[f])
        out = reader.GetClientSideObject().GetOutputDataObject(0)
        pts = numpy_support.vtk_to_numpy(out.GetPoints().GetData())
        check(pts.dtype == np.float32 and np.array_equal(pts, frames[f]),
              "%s: points at t=%g equal the stm tool's frame %d" % (name, tv[f], f))
        check(out.GetFieldData().GetArray("stm_frame").GetValue(0) == f,
              "%s: field data stm_frame = %d" % (name, f))
    # Between two frames the nearest one is shown.
    if len(tv) > 3:
        reader.UpdatePipeline(tv[2] + 0.2 * (tv[3] - tv[2]))
        out = reader.GetClientSideObject().GetOutputDataObject(0)
        check(np.array_equal(numpy_support.vtk_to_numpy(out.GetPoints().GetData()), frames[2]),
              "%s: a time between frames 2 and 3 shows frame 2" % name)
    group = out.GetPointData().GetArray("stm_group")
    check(group is not None and group.GetNumberOfTuples() == frames.shape[1],
          "%s: point array stm_group, one label per vertex" % name)
    for a in ("stm_segment", "stm_segment_case", "stm_num_groups"):
        check(out.GetFieldData().GetArray(a) is not None, "%s: field data %s" % (name, a))
    check(out.GetNumberOfCells() > 0, "%s: cells" % name)
    Delete(reader)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--stm", required=True)
    p.add_argument("--tmp", required=True)
    p.add_argument("--data", required=True)
    a = p.parse_args()
    os.makedirs(a.tmp, exist_ok=True)

    LoadPlugin(a.plugin, remote=False)

    obj, pc2 = os.path.join(a.tmp, "sheet.obj"), os.path.join(a.tmp, "sheet.pc2")
    anim2pvd.write_sheet(obj, pc2)
    sheet = os.path.join(a.tmp, "sheet_pvpython.stm")
    subprocess.run([a.stm, "encode", "--mesh", obj, pc2, "-o", sheet, "--mode", "adaptive",
                    "--gamma-max", "20"],
                   check=True, stdout=subprocess.DEVNULL)
    check_file(a.stm, a.tmp, sheet, "sheet", [0, 1, 17, 59, 30])

    samba = os.path.join(a.tmp, "samba.stm")  # made by the paraview_encode_samba fixture
    if os.path.isfile(samba):
        check_file(a.stm, a.tmp, samba, "samba", [0, 50, 174, 99, 100])
    else:
        print("skip samba: no %s" % samba)

    # A file cut short (a crashed encoder): ParaView shows its complete frames.
    data = open(sheet, "rb").read()
    cut = os.path.join(a.tmp, "sheet_pvpython_cut.stm")
    with open(cut, "wb") as f:
        f.write(data[: len(data) * 6 // 10])
    info = json.loads(subprocess.run([a.stm, "info", "--json", cut], check=True,
                                     capture_output=True, text=True).stdout)
    reader = OpenDataFile(cut)
    tv = [float(t) for t in reader.TimestepValues]
    check(info["truncated"] and 0 < info["frames"] < 60 and len(tv) == info["frames"],
          "truncated file: %d TimestepValues = the %d complete frames" % (len(tv), info["frames"]))
    reader.UpdatePipeline(tv[-1])
    out = reader.GetClientSideObject().GetOutputDataObject(0)
    check(out.GetNumberOfPoints() == 240, "truncated file: its last complete frame reads")
    Delete(reader)

    # PV_PLUGIN_PATH: a fresh pvpython finds the plugin with no LoadPlugin call.
    pvpython = shutil.which("pvpython")
    env = dict(os.environ, PV_PLUGIN_PATH=os.path.dirname(os.path.dirname(a.plugin)))
    code = ("from paraview.simple import OpenDataFile\n"
            "r = OpenDataFile(%r)\n"
            "print('proxy', r.GetXMLName() if r else None)\n" % sheet)
    res = subprocess.run([pvpython, "-c", code], env=env, capture_output=True, text=True)
    check("proxy STMReader" in res.stdout, "PV_PLUGIN_PATH loads the plugin (%s)"
          % res.stdout.strip().splitlines()[-1:] if res.stdout else res.stderr[-300:])

    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
