#!/usr/bin/env pvpython
"""pvd2stm: convert a .pvd series of .vtu/.vtp files with fixed connectivity to a
libstm .stm animation, and back.

    pvpython pvd2stm.py series.pvd out.stm [--codec trajectory|paper|quantized]
                        [--mode long|adaptive|fixed] [--target-kg X] [--target-sted X]
                        [--max-error E] [--max-error-rel X] [--omega 0.999]
                        [--quant-bits N] [--block N] [--groups N] [--json]
    pvpython pvd2stm.py anim.stm back.pvd [--reference series.pvd] [--json]

.pvd -> .stm reads the series with ParaView's PVD reader and writes it with the
STMReader plugin's writer (vtkSTMWriter: every time step, streamed), then reads the
.stm back with the plugin's reader and reports the sizes before and after and the
error: KG error (Karni & Gotsman, the paper's Eq. 11, in percent) and the largest
coordinate error.  The defaults are libstm's (and the stm tool's): the trajectory
codec in long blocks at a KG error of 0.5 %.  --max-error-rel is taken against the
bounding-box diagonal of the whole series, as `stm encode` and pystm.encode do, and
passed to the writer as its ReferenceExtent; the report gives that diagonal.  --omega and --quant-bits apply to the paper
codecs (--codec paper|quantized).  .stm -> .pvd writes one zlib-compressed .vtu per frame (as ParaView
writes them) into a folder next to the .pvd; with --reference it also reports the
error against the original series.

The plugin is found from --plugin PATH, else $STM_PARAVIEW_PLUGIN, else it must be
loaded already (PV_PLUGIN_PATH).  Exit status: 0 success, 1 failure, 2 bad usage.
"""
import argparse
import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np


# The writer's Codec and Mode values: stm.h's stm_codec and stm_mode ids under their
# stm_codec_name / stm_mode_name (pvpython cannot call libstm itself; the plugin's test
# checks the writer's XML against the library), and "libstm", the trajectory codec's
# former name.
CODECS = {"trajectory": 3, "libstm": 3, "paper": 1, "quantized": 2}
MODES = {"long": 2, "adaptive": 1, "fixed": 0}


def fail(msg):
    print("pvd2stm: error: " + msg, file=sys.stderr)
    sys.exit(1)


def load_plugin(path):
    from paraview import servermanager
    from paraview.simple import LoadPlugin
    path = path or os.environ.get("STM_PARAVIEW_PLUGIN")
    if path:
        if not os.path.isfile(path):
            fail("no plugin at %s" % path)
        LoadPlugin(path, remote=False)
    if servermanager.ProxyManager().GetPrototypeProxy("sources", "STMReader") is None:
        fail("the STMReader plugin is not loaded: pass --plugin "
             "build/lib/paraview-5.11/plugins/STMReader/STMReader.so or set PV_PLUGIN_PATH")


def series_bytes(pvd_path):
    """Bytes of a .pvd file plus every file it references."""
    total = os.path.getsize(pvd_path)
    base = os.path.dirname(os.path.abspath(pvd_path))
    for ds in ET.parse(pvd_path).getroot().iter("DataSet"):
        f = ds.get("file")
        if f:
            total += os.path.getsize(os.path.join(base, f))
    return total


def timestep_values(proxy):
    t = proxy.TimestepValues
    if t is None:
        return []
    if isinstance(t, (int, float)):
        return [float(t)]
    return [float(x) for x in t]


def point_frames(proxy, what):
    """Points of every time step of a reader proxy: times, array [F, V, 3], float64 when
    the points are double (a .stm of float64 input reads back as double), else float32."""
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonDataModel import vtkPointSet
    times = timestep_values(proxy) or [0.0]
    frames = []
    for t in times:
        proxy.UpdatePipeline(t)
        data = proxy.GetClientSideObject().GetOutputDataObject(0)
        if not isinstance(data, vtkPointSet):
            fail("%s: time %g holds a %s; a .stm file needs one unstructured grid or "
                 "polydata per time step" % (what, t, data.GetClassName()))
        if data.GetNumberOfPoints() == 0:
            fail("%s: time %g has no points" % (what, t))
        xyz = numpy_support.vtk_to_numpy(data.GetPoints().GetData())
        xyz = xyz.astype(np.float64 if xyz.dtype == np.float64 else np.float32)
        if frames and xyz.shape != frames[0].shape:
            fail("%s: the point count changes at time %g (%d, was %d)"
                 % (what, t, xyz.shape[0], frames[0].shape[0]))
        frames.append(xyz.copy())
    return times, np.stack(frames)


def errors(original, decoded):
    """KG error in percent (E(A) = each frame's centroid) and max |a - a'|."""
    a = original.astype(np.float64)
    b = decoded.astype(np.float64)
    centred = a - a.mean(axis=1, keepdims=True)
    denom = np.linalg.norm(centred)
    kg = 100.0 * np.linalg.norm(a - b) / denom if denom > 0 else float("nan")
    return kg, float(np.abs(a - b).max())


def diagonal(frames):
    """Diagonal of the bounding box of every point of every frame [F, V, 3]."""
    pts = frames.reshape(-1, 3).astype(np.float64)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def open_pvd(path):
    from paraview.simple import PVDReader
    return PVDReader(FileName=path)


MISSED = ((1, "KG target"), (2, "motion target"), (4, "error bound"), (8, "STED target"))


def recorded_figures(proxy):
    """The STM_* field data (what the encoder recorded) of a reader proxy's output."""
    data = proxy.GetClientSideObject().GetOutputDataObject(0)
    fd = data.GetFieldData()
    out = {}
    for i in range(fd.GetNumberOfArrays()):
        name = fd.GetArrayName(i)
        if name and name.startswith("STM_") and not name.startswith("STM_segment_"):
            out[name] = fd.GetArray(i).GetTuple1(0)
    return out


def encode(args):
    from paraview.simple import Delete, OpenDataFile, SaveData
    src = open_pvd(args.input)
    times, original = point_frames(src, args.input)
    if os.path.exists(args.output):
        os.remove(args.output)
    # As the stm tool and pystm.encode do: a relative bound is taken against the whole
    # series' diagonal (every frame is loaded anyway), declared to libstm as the
    # reference extent and recorded in the file with MaxErrorRel.
    extent = diagonal(original) if args.max_error_rel and not args.max_error else 0.0
    SaveData(args.output, proxy=src, Codec=CODECS[args.codec], Mode=MODES[args.mode],
             TargetKG=args.target_kg, TargetSTED=args.target_sted, MaxError=args.max_error,
             MaxErrorRel=args.max_error_rel, ReferenceExtent=extent, Omega=args.omega,
             QuantBits=args.quant_bits, BlockFrames=args.block, Groups=args.groups,
             TargetMotion=args.target_motion,
             AcceptMissedTarget=1 if args.accept_missed_target else 0)
    Delete(src)
    if not os.path.isfile(args.output):
        fail("writing %s failed (see the message above)" % args.output)
    back = OpenDataFile(args.output)
    _, decoded = point_frames(back, args.output)
    recorded = recorded_figures(back)
    Delete(back)
    # The writer reports a missed promise as an error but keeps the complete file:
    # the file's own record says so, and so does the exit status.
    missed = int(recorded.get("STM_missed_targets", 0))
    if missed and not args.accept_missed_target:
        fail("%s is complete but misses its %s (see the message above; "
             "--accept-missed-target accepts it)"
             % (args.output, ", ".join(n for b, n in MISSED if missed & b)))
    kg, maxerr = errors(original, decoded)
    return {"input": args.input, "output": args.output, "frames": len(times),
            "vertices": int(original.shape[1]), "input_bytes": series_bytes(args.input),
            "output_bytes": os.path.getsize(args.output), "kg_error_percent": kg,
            "max_error": maxerr, "diagonal": diagonal(original), "codec": args.codec,
            "target_motion": args.target_motion, "missed_targets": missed,
            "recorded": recorded,
            "mode": args.mode, "target_kg": args.target_kg, "target_sted": args.target_sted,
            "max_error_bound": args.max_error, "max_error_rel": args.max_error_rel,
            "omega": args.omega, "quant_bits": args.quant_bits, "block": args.block,
            "groups": args.groups}


def write_vtk_xml(data, path):
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter, vtkXMLUnstructuredGridWriter
    w = vtkXMLPolyDataWriter() if path.endswith(".vtp") else vtkXMLUnstructuredGridWriter()
    w.SetInputData(data)
    w.SetFileName(path)
    # What ParaView's writers do by default: appended raw data, zlib-compressed.
    w.SetDataModeToAppended()
    w.EncodeAppendedDataOff()
    w.SetCompressorTypeToZLib()
    if not w.Write():
        fail("cannot write %s" % path)


def write_pvd(pvd_path, times, files):
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, f in zip(times, files):
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=f)
    tmp = pvd_path + ".partial"
    ET.ElementTree(root).write(tmp, xml_declaration=True, encoding="utf-8")
    os.replace(tmp, pvd_path)


def decode(args):
    from paraview.simple import Delete, OpenDataFile
    src = OpenDataFile(args.input)
    if src is None or src.GetXMLName() != "STMReader":
        fail("%s is not read by the STMReader plugin" % args.input)
    times = timestep_values(src)
    stem = os.path.splitext(os.path.basename(args.output))[0]
    folder = os.path.join(os.path.dirname(os.path.abspath(args.output)), stem)
    os.makedirs(folder, exist_ok=True)
    files, frames = [], []
    for i, t in enumerate(times):
        src.UpdatePipeline(t)
        data = src.GetClientSideObject().GetOutputDataObject(0)
        rel = "%s/%s_%06d.vtu" % (stem, stem, i)
        write_vtk_xml(data, os.path.join(os.path.dirname(os.path.abspath(args.output)), rel))
        files.append(rel)
        if args.reference:
            from vtkmodules.util import numpy_support
            frames.append(numpy_support.vtk_to_numpy(data.GetPoints().GetData()).copy())
    Delete(src)
    write_pvd(args.output, times, files)
    out = {"input": args.input, "output": args.output, "frames": len(times),
           "input_bytes": os.path.getsize(args.input),
           "output_bytes": series_bytes(args.output)}
    if args.reference:
        ref = open_pvd(args.reference)
        _, original = point_frames(ref, args.reference)
        Delete(ref)
        if original.shape != np.stack(frames).shape:
            fail("%s does not have the frames and points of %s" % (args.reference, args.input))
        out["kg_error_percent"], out["max_error"] = errors(original, np.stack(frames))
        out["diagonal"] = diagonal(original)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", help=".pvd series (to encode) or .stm file (to decode)")
    p.add_argument("output", help=".stm (from a .pvd) or .pvd (from a .stm)")
    p.add_argument("--codec", choices=("trajectory", "libstm", "paper", "quantized"),
                   default="trajectory",
                   help="payload codec (default trajectory; libstm is its former name)")
    p.add_argument("--mode", choices=("long", "adaptive", "fixed"), default="long",
                   help="segmentation (default long blocks)")
    p.add_argument("--target-kg", type=float, default=0.5,
                   help="trajectory codec: target KG error in percent")
    p.add_argument("--target-motion", type=float, default=5.0,
                   help="trajectory codec with --target-kg: motion target in percent "
                        "(0 = off)")
    p.add_argument("--accept-missed-target", action="store_true",
                   help="a complete file that misses a target is a warning, not an error")
    p.add_argument("--target-sted", type=float, default=0.0,
                   help="trajectory codec: target STED, a fraction (0 = off)")
    p.add_argument("--max-error", type=float, default=0.0,
                   help="trajectory codec: bound on every coordinate's error (0 = off)")
    p.add_argument("--max-error-rel", type=float, default=0.0,
                   help="trajectory codec: the bound as a fraction of the bounding-box "
                        "diagonal of the whole series (0 = off)")
    p.add_argument("--omega", type=float, default=0.99,
                   help="paper codecs: PCA persistence rate (0, 1]")
    p.add_argument("--quant-bits", type=int, default=0,
                   help="paper codecs: 0 = float32, 8..24 = quantized")
    p.add_argument("--block", type=int, default=25, help="frames per block in fixed mode")
    p.add_argument("--groups", type=int, default=4, help="maximal vertex groups")
    p.add_argument("--reference", help="original .pvd, to report the error of a decode")
    p.add_argument("--plugin", help="path of STMReader.so")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    args = p.parse_args(argv)

    src_ext = os.path.splitext(args.input)[1].lower()
    dst_ext = os.path.splitext(args.output)[1].lower()
    if not os.path.isfile(args.input):
        fail("no such file: %s" % args.input)
    load_plugin(args.plugin)
    if src_ext == ".pvd" and dst_ext == ".stm":
        report = encode(args)
    elif src_ext == ".stm" and dst_ext == ".pvd":
        report = decode(args)
    else:
        p.print_usage(sys.stderr)
        print("pvd2stm: convert .pvd to .stm or .stm to .pvd", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        ratio = report["input_bytes"] / max(report["output_bytes"], 1)
        print("%s -> %s: %d frames" % (report["input"], report["output"], report["frames"]))
        print("size: %d -> %d bytes (ratio %.2f)" % (report["input_bytes"],
                                                      report["output_bytes"], ratio))
        if "codec" in report:
            print("codec %s, mode %s, --target-kg %g, --target-sted %g, --max-error %g, "
                  "--max-error-rel %g, --omega %g, --quant-bits %d, --block %d, --groups %d"
                  % (report["codec"], report["mode"], report["target_kg"],
                     report["target_sted"], report["max_error_bound"],
                     report["max_error_rel"], report["omega"], report["quant_bits"],
                     report["block"], report["groups"]))
        if "kg_error_percent" in report:
            print("KG error: %.4f %%, max error: %g" % (report["kg_error_percent"],
                                                       report["max_error"]), end="")
            print(" (%g of the diagonal %g)" % (report["max_error"] / report["diagonal"],
                                                report["diagonal"])
                  if report.get("diagonal") else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
