"""pvpython test of the writer and the converter: .pvd (.vtu and .vtp) -> .stm through
pvd2stm.py (ParaView's PVD reader + the plugin's writer) stays within the codec's error
bound (with omega w, KG <= 100*sqrt(1-w) percent), .stm -> .pvd gives back exactly
the reader's frames, codec parameters reach the file, and a series whose connectivity
changes is refused with a clear error and no output file."""
import argparse
import json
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
    cmd = [a.pvpython, os.path.join(SCRIPTS, "pvd2stm.py"), *args, "--plugin", a.plugin, "--json"]
    return subprocess.run(cmd, capture_output=True, text=True)


def roundtrip(a, name, frames, times, faces, polydata, omega):
    ext = "vtp" if polydata else "vtu"
    pvd = os.path.join(a.tmp, "%s_%s.pvd" % (name, ext))
    stm = os.path.join(a.tmp, "%s_%s.stm" % (name, ext))
    back = os.path.join(a.tmp, "%s_%s_back.pvd" % (name, ext))
    anim2pvd.write_series(frames, times, faces, pvd, polydata)

    res = run_pvd2stm(a, pvd, stm, "--omega", str(omega))
    check(res.returncode == 0, "%s.%s: pvd2stm .pvd -> .stm succeeds %s" % (name, ext, res.stderr[-400:]))
    if res.returncode:
        return
    report = json.loads(res.stdout[res.stdout.index("{"):])
    bound = 100 * math.sqrt(1 - omega)
    check(report["frames"] == len(frames), "%s.%s: %d frames written" % (name, ext, len(frames)))
    check(report["output_bytes"] < report["input_bytes"],
          "%s.%s: %d -> %d bytes" % (name, ext, report["input_bytes"], report["output_bytes"]))

    # Check independently of the script: the plugin's reader against the originals.
    reader = OpenDataFile(stm)
    got_times, decoded = pvd2stm.point_frames(reader, stm)
    Delete(reader)
    check(np.allclose(got_times, times, rtol=0, atol=1e-6), "%s.%s: times kept" % (name, ext))
    kg, maxerr = pvd2stm.errors(frames, decoded)
    check(kg <= bound, "%s.%s: KG %.4f %% <= 100*sqrt(1-%g) = %.3f %% (max error %g)"
          % (name, ext, kg, omega, bound, maxerr))
    check(abs(kg - report["kg_error_percent"]) < 1e-9, "%s.%s: pvd2stm reports that KG" % (name, ext))

    res = run_pvd2stm(a, stm, back, "--reference", pvd)
    check(res.returncode == 0, "%s.%s: pvd2stm .stm -> .pvd succeeds %s" % (name, ext, res.stderr[-400:]))
    if res.returncode:
        return
    src = PVDReader(FileName=back)
    _, again = pvd2stm.point_frames(src, back)
    Delete(src)
    check(np.array_equal(again, decoded), "%s.%s: the .pvd written back holds the reader's frames exactly"
          % (name, ext))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--plugin", required=True)
    p.add_argument("--pvpython", required=True)
    p.add_argument("--scripts")
    p.add_argument("--tmp", required=True)
    p.add_argument("--data", required=True)
    a = p.parse_args()
    os.makedirs(a.tmp, exist_ok=True)
    LoadPlugin(a.plugin, remote=False)

    obj, pc2 = os.path.join(a.tmp, "rt_sheet.obj"), os.path.join(a.tmp, "rt_sheet.pc2")
    anim2pvd.write_sheet(obj, pc2, frames=50)
    _, faces = anim2pvd.read_obj(obj)
    frames, times = anim2pvd.read_pc2(pc2)
    roundtrip(a, "sheet", frames, times, faces, polydata=False, omega=0.999)
    roundtrip(a, "sheet", frames, times, faces, polydata=True, omega=0.99)

    real = os.path.join(a.data, "robot-dance", "robot-dance")
    if os.path.isfile(real + ".pc2"):
        _, faces_r = anim2pvd.read_obj(real + ".obj")
        frames_r, times_r = anim2pvd.read_pc2(real + ".pc2", 60)
        roundtrip(a, "robot-dance", frames_r, times_r, faces_r, polydata=False, omega=0.999)
    else:
        print("skip robot-dance: no shared data")

    # Codec parameters reach the file (fixed mode, 12-bit quantization, 10-frame blocks).
    pvd = os.path.join(a.tmp, "sheet_vtu.pvd")
    stm = os.path.join(a.tmp, "sheet_params.stm")
    res = run_pvd2stm(a, pvd, stm, "--mode", "fixed", "--quant-bits", "12", "--block", "10")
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
    check(not os.path.exists(bad_stm) and not os.path.exists(bad_stm + ".partial"),
          "changing connectivity: no output file left")

    print("%d failure(s)" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
