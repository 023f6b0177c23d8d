#!/usr/bin/env pvpython
"""pvd2stm: convert a .pvd series of .vtu/.vtp files with fixed connectivity to a
libstm .stm animation, and back.

    pvpython pvd2stm.py series.pvd out.stm [--codec trajectory|paper|quantized]
                        [--mode long|adaptive|fixed] [--target-kg X] [--target-motion X]
                        [--target-sted X] [--target-normal DEG] [--target-normal-p95 DEG]
                        [--max-error E] [--max-error-rel X]
                        [--omega 0.999] [--quant-bits N] [--block N] [--groups N]
                        [--array-error-rel X] [--array-bound NAME=REL]
                        [--array-rms-rel X] [--array-rms NAME=REL]
                        [--drop-arrays NAME,...] [--drop-all-arrays]
                        [--accept-miss] [--json]
    pvpython pvd2stm.py anim.stm back.pvd [--reference series.pvd] [--json]
    pvpython pvd2stm.py series.pvd out.pstm [the same options as to .stm]

.pvd -> .pstm (a .pvd of .pvtu pieces, or of .vtu files: one piece) writes a
partitioned dataset (docs/format.md, "Partitioned datasets"): one .stm part per
piece in out/out_<k>.stm, each encoded as a whole series is, with the bounding-box
diagonal of the whole dataset over all frames as every part's reference extent and
each float array's range over all parts as its reference range; the pieces'
GlobalIds become the static int64 point array stm_global_point_ids when every piece
has them; the index out.pstm is written last (a temporary file, renamed).  The
report gives every part and the total (the parts plus the index).

.pvd -> .stm reads the series with ParaView's PVD reader and encodes it with pystm
(libstm's streaming encoder): the points keep their VTK precision, float64 points
going in as float64 (stm_encoder_push_frames_f64: coded relative to an origin near
the body, so a model far from the origin keeps its precision) and float32 points as
float32.  It then reports the sizes before and after and what the file records the
encoder achieved (pystm's Reader.stats, measured by libstm on every segment against
the points as given): KG error (Karni & Gotsman, the paper's Eq. 11, in percent),
motion error (the RMS error of the displacement from the first frame relative to the
RMS displacement, in percent) and the largest coordinate error.  The defaults are
libstm's (and the stm tool's): the trajectory codec in long blocks at libstm's visual
default (every segment with STED at most 0.01, vertex normals within 1 degree on
average and 3 at the 95th percentile, KG at most 0.5 % and a motion error of 5 %;
--target-kg 0.5 gives 0.5.0's smaller files with visibly rough shading).  --max-error-rel is taken against the bounding-box
diagonal of the whole series, as `stm encode` and pystm.encode do, and declared as
the reference extent; the report gives that diagonal.  --omega and --quant-bits
apply to the paper codecs (--codec paper|quantized).

Every point and cell array of the series is stored (format 1.3) in its own type:
stored once (static) when it is identical in every step, else at every step, exactly
by default.  --array-error-rel X stores every time-varying float array within X
times its range over the whole series (the range is declared to libstm as the
array's reference range); --array-bound NAME=REL sets one array's (0: exact).
--array-rms-rel X gives every time-varying float array a target RMS error of X times
its range instead (libstm chooses the coarsest grid that meets it on every segment,
so on the whole file), --array-rms NAME=REL one array's (0: none); with a bound too,
both hold.  Integer and static arrays are always exact.  An array that cannot be stored
(strings, bits, more than 9 components, a component count or type that changes
between steps, an array missing from some steps) is refused, naming it, unless
--drop-arrays NAME,... or --drop-all-arrays leaves it out.  The report lists every
array stored with its bound, bytes and the largest and RMS errors libstm measured,
and the ratio counts what was stored (positions, times, cells and arrays).

When the file is complete but misses a target (KG, motion, STED or the bound, or an
array's bound or RMS target: libstm's STM_WARNING_TARGET_MISSED), pvd2stm says which, keeps the complete file and
exits with status 3, unless --accept-miss is given (then it warns and exits 0).

.stm -> .pvd reads the file with the STMReader plugin and writes one zlib-compressed
.vtu per frame (as ParaView writes them) into a folder next to the .pvd, with the
file's arrays as pystm reads them (their own dtype; they replace any array of the
same name the plugin gives); it reports
the file's recorded figures, and with --reference also the errors against the
original series (pystm.metrics).

pystm is imported from --pystm DIR (a site-packages folder, or a virtual environment
such as build/venv made by scripts/python_setup.sh), else $STM_PYSTM_PATH, else the
interpreter's own packages.  The plugin (needed for .stm -> .pvd only) is found from
--plugin PATH, else $STM_PARAVIEW_PLUGIN, else it must be loaded already
(PV_PLUGIN_PATH).  Exit status: 0 success, 1 failure, 2 bad usage, 3 a target missed
(the file is complete; see --accept-miss).
"""
import argparse
import glob
import json
import math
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


EXIT_MISSED = 3


def fail(msg, status=1):
    print("pvd2stm: error: " + msg, file=sys.stderr)
    sys.exit(status)


def import_pystm(where):
    """pystm, from `where` (a site-packages folder or a virtual environment), else
    $STM_PYSTM_PATH, else the interpreter's own packages.  The folder goes to the end
    of sys.path, so that ParaView's own numpy stays the one imported."""
    where = where or os.environ.get("STM_PYSTM_PATH")
    if where:
        found = sorted(glob.glob(os.path.join(where, "lib", "python3*", "site-packages")))
        folder = found[-1] if found else where
        if not os.path.isdir(folder):
            fail("--pystm %s: no such folder" % where)
        if folder not in sys.path:
            sys.path.append(folder)
    try:
        import pystm
    except ImportError as e:
        fail("cannot import pystm (%s): pass --pystm build/venv (made by "
             "scripts/python_setup.sh) or set STM_PYSTM_PATH" % e)
    return pystm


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


def cells_of(data):
    """The cells of a vtkPointSet as VTK arrays (types uint8, offsets, connectivity),
    polydata converted as an unstructured grid (verts, lines, polys, strips)."""
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid
    if not isinstance(data, vtkUnstructuredGrid):
        from vtkmodules.vtkFiltersCore import vtkAppendFilter
        f = vtkAppendFilter()
        f.AddInputData(data)
        f.Update()
        data = f.GetOutput()
    if data.GetNumberOfCells() == 0:
        return (np.zeros(0, np.uint8), np.zeros(1, np.int64), np.zeros(0, np.int64))
    cells = data.GetCells()
    types = numpy_support.vtk_to_numpy(data.GetCellTypesArray()).astype(np.uint8)
    offsets = numpy_support.vtk_to_numpy(cells.GetOffsetsArray()).astype(np.int64)
    conn = numpy_support.vtk_to_numpy(cells.GetConnectivityArray()).astype(np.int64)
    bad = np.flatnonzero(~np.isin(types, STORED_TYPES + [VTK_VOXEL, VTK_PIXEL]))
    if bad.size:
        from vtkmodules.vtkCommonDataModel import vtkCellTypes
        t = int(types[bad[0]])
        name = vtkCellTypes.GetClassNameFromTypeId(t) or "cell"
        fail("cell %d is a %s (VTK type %d), which libstm does not store: %s"
             % (bad[0], name, t, advice_for(t)))
    # Voxels and pixels are hexahedra and quads whose points VTK numbers row by row:
    # stored as those types, points reordered (as the ParaView writer does).
    for t, order, new in ((VTK_VOXEL, [0, 1, 3, 2, 4, 5, 7, 6], 12), (VTK_PIXEL, [0, 1, 3, 2], 9)):
        for c in np.flatnonzero(types == t):
            ids = conn[offsets[c]:offsets[c + 1]].copy()
            conn[offsets[c]:offsets[c + 1]] = ids[order]
            types[c] = new
    return types, offsets, conn


#: VTK cell types libstm stores (stm_cell_type: vertex, poly-vertex excluded; the
#: fixed-size quadratic cells 21-29 and 34, format 1.5), and what to do with some others.
STORED_TYPES = [1, 3, 4, 5, 7, 9, 10, 12, 13, 14, 21, 22, 23, 24, 25, 26, 27, 28, 29, 34]
VTK_PIXEL, VTK_VOXEL = 8, 11
ADVICE = {6: "apply Triangulate first", 42: "apply Tetrahedralize first",
          41: "apply Tetrahedralize first", 0: "remove the empty cells first"}


def advice_for(t):
    """What to do with a VTK cell type libstm does not store (the writer's AdviceFor)."""
    if t in ADVICE:
        return ADVICE[t]
    if 60 <= t <= 81:  # higher-order, Lagrange and Bezier cells of any order
        return ("apply Tessellate first: libstm stores linear cells and VTK's fixed-size "
                "quadratic cells (VTK types 21-29 and 34), not Lagrange or Bezier cells of "
                "any order")
    return ("apply Tessellate first: libstm stores linear cells and the quadratic cells "
            "of VTK types 21-29 and 34")


def same_cells(a, b):
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b))


#: Arrays that are not the user's data: the reader's own group labels, VTK's ghosts.
NOT_DATA = ("stm_group", "vtkGhostType")

#: numpy dtypes a .stm array holds (stm_dtype of stm.h).
STORABLE = ("int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
            "float32", "float64")
MAX_COMPONENTS = 9


def describe_array(assoc, a):
    comps = a.GetNumberOfComponents()
    return "%s array %s (%s, %d component%s)" % (
        assoc, a.GetName() or "(unnamed)", a.GetDataTypeAsString(), comps,
        "" if comps == 1 else "s")


def gather_arrays(data, step, store):
    """Adds the point and cell arrays of one time step to `store`:
    {(association, name): {"desc", "steps": {step: numpy values or None}, "problem"}}.
    Arrays numpy cannot hold as numbers (strings, bits, variants) get a problem."""
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonCore import vtkBitArray, vtkDataArray
    for assoc, fd in (("point", data.GetPointData()), ("cell", data.GetCellData())):
        for i in range(fd.GetNumberOfArrays()):
            a = fd.GetAbstractArray(i)
            name = a.GetName() or "(unnamed)"
            if name in NOT_DATA:
                continue
            e = store.setdefault((assoc, name), {"desc": describe_array(assoc, a),
                                                 "steps": {}, "problem": None})
            if isinstance(a, vtkBitArray):
                e["problem"] = "a bit array (vtkBitArray): store it as unsigned char"
                e["steps"][step] = None
            elif not isinstance(a, vtkDataArray):
                e["problem"] = "a %s: only numbers can be stored" % a.GetClassName()
                e["steps"][step] = None
            else:
                v = numpy_support.vtk_to_numpy(a).copy()
                e["steps"][step] = v.reshape(v.shape[0], -1) if v.ndim > 1 else v


def settle_arrays(store, num_steps, what, drop):
    """The arrays to store, from what gather_arrays collected over every step, as
    (stored, dropped): stored a list of {"association", "name", "desc", "values"
    ([F, N] or [F, N, C], or one step's for a static one), "static"}; dropped the
    descriptions of the arrays `drop` names ("*": all).  An array that cannot be
    stored and is not dropped is refused, naming it: nothing is left out in silence."""
    stored, dropped, problems = [], [], []
    for (assoc, name), e in sorted(store.items()):
        if drop == "*" or name in drop:
            dropped.append(e["desc"])
            continue
        steps = e["steps"]
        if e["problem"]:
            problems.append("%s is %s" % (e["desc"], e["problem"]))
            continue
        if len(steps) < num_steps:
            missing = [i for i in range(num_steps) if i not in steps]
            problems.append("%s is missing from time step%s %s (present in %d of %d)"
                            % (e["desc"], "s" if len(missing) > 1 else "",
                               ", ".join(str(i) for i in missing[:5]) +
                               (", ..." if len(missing) > 5 else ""), len(steps), num_steps))
            continue
        shapes = {i: v.shape[1:] for i, v in steps.items()}
        first = shapes[0]
        other = next((i for i in range(num_steps) if shapes[i] != first), None)
        if other is not None:
            c0 = first[0] if first else 1
            c1 = shapes[other][0] if shapes[other] else 1
            problems.append("%s has %d component%s at time step 0 and %d at time step %d"
                            % (e["desc"], c0, "" if c0 == 1 else "s", c1, other))
            continue
        dtypes = {i: v.dtype for i, v in steps.items()}
        other = next((i for i in range(num_steps) if dtypes[i] != dtypes[0]), None)
        if other is not None:
            problems.append("%s is %s at time step 0 and %s at time step %d"
                            % (e["desc"], dtypes[0], dtypes[other], other))
            continue
        if dtypes[0].name not in STORABLE:
            problems.append("%s has the type %s, which a .stm file does not store"
                            % (e["desc"], dtypes[0]))
            continue
        comps = first[0] if first else 1
        if comps > MAX_COMPONENTS:
            problems.append("%s has %d components; a .stm array has at most %d"
                            % (e["desc"], comps, MAX_COMPONENTS))
            continue
        values = np.stack([steps[i] for i in range(num_steps)])
        equal_nan = values.dtype.kind == "f"
        static = all(np.array_equal(values[i], values[0], equal_nan=equal_nan)
                     for i in range(1, num_steps))
        stored.append({"association": assoc, "name": name, "desc": e["desc"],
                       "values": values[0] if static else values, "static": static})
    if problems:
        names = sorted({n for (_, n), e in store.items() if drop != "*" and n not in drop
                        and any(p.startswith(e["desc"]) for p in problems)})
        fail("%s: %s cannot be stored in a .stm file: %s; pass --drop-arrays %s (or "
             "--drop-all-arrays) to convert without %s"
             % (what, "this array" if len(problems) == 1 else "these arrays",
                "; ".join(problems), ",".join(names),
                "it" if len(problems) == 1 else "them"))
    return stored, dropped


def array_range(values):
    """Largest minus smallest finite value over every component and step."""
    finite = values[np.isfinite(values)]
    return float(finite.max().astype(np.float64) - finite.min().astype(np.float64)) \
        if finite.size else 0.0


def parse_array_bounds(specs, option="--array-bound", zero="exact"):
    """--array-bound (or --array-rms) NAME=REL, repeatable or comma-separated, as
    {name: rel}."""
    out = {}
    for spec in specs or []:
        for item in filter(None, spec.split(",")):
            name, sep, value = item.rpartition("=")
            try:
                rel = float(value)
            except ValueError:
                rel = -1
            if not sep or not name or not (0 <= rel <= 1) or not math.isfinite(rel):
                fail("%s %s: expected NAME=REL with REL in [0, 1] (0: %s)"
                     % (option, item, zero), 2)
            out[name] = rel
    return out


def point_frames(proxy, what, with_cells=False, arrays=None):
    """Points of every time step of a reader proxy: times and an array [F, V, 3] in
    the points' own precision (float64 for double VTK points, else float32); with
    `with_cells`, also the cells of step 0, checked to be the same at every step.
    With `arrays` (a dict), the point and cell arrays of every step are gathered into
    it (gather_arrays; settle_arrays decides what is stored)."""
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonDataModel import vtkPointSet
    times = timestep_values(proxy) or [0.0]
    frames = []
    cells = None
    for step, t in enumerate(times):
        proxy.UpdatePipeline(t)
        data = proxy.GetClientSideObject().GetOutputDataObject(0)
        if not isinstance(data, vtkPointSet):
            fail("%s: time %g holds a %s; a .stm file needs one unstructured grid or "
                 "polydata per time step%s" % (what, t, data.GetClassName(),
                                               " (apply MergeBlocks first)"
                                               if data.IsA("vtkCompositeDataSet") else ""))
        if data.GetNumberOfPoints() == 0:
            fail("%s: time %g has no points" % (what, t))
        if arrays is not None:
            gather_arrays(data, step, arrays)
        xyz = numpy_support.vtk_to_numpy(data.GetPoints().GetData())
        xyz = xyz.astype(np.float64 if xyz.dtype == np.float64 else np.float32)
        if frames and xyz.shape != frames[0].shape:
            fail("%s: the connectivity changes at time step %d (t = %g): %d points where "
                 "step 0 has %d" % (what, step, t, xyz.shape[0], frames[0].shape[0]))
        if with_cells:
            c = cells_of(data)
            if cells is None:
                cells = c
            elif not same_cells(c, cells):
                fail("%s: the connectivity changes at time step %d (t = %g): %d cells where "
                     "step 0 has %d; a .stm file needs the same points and cells in every "
                     "time step" % (what, step, t, len(c[0]), len(cells[0])))
        frames.append(xyz.copy())
    if with_cells:
        return times, np.stack(frames), cells
    return times, np.stack(frames)


def stats_report(stats):
    """The file's recorded figures (pystm.ErrorStats) as report entries."""
    def num(x):
        return None if math.isnan(x) else x
    return {"kg_error_percent": num(stats.kg_percent), "max_error": stats.max_error,
            "motion_error_percent": num(stats.motion_percent), "sted": num(stats.sted),
            "missed": sorted(stats.missed), "stats_recorded": stats.recorded}


def diagonal(frames):
    """Diagonal of the bounding box of every point of every frame [F, V, 3]."""
    pts = frames.reshape(-1, 3).astype(np.float64)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def open_pvd(path):
    from paraview.simple import PVDReader
    return PVDReader(FileName=path)


def encode(args):
    from paraview.simple import Delete
    pystm = import_pystm(args.pystm)
    src = open_pvd(args.input)
    drop = "*" if args.drop_all_arrays else set(filter(None, args.drop_arrays.split(",")))
    gathered = {}
    times, original, (types, offsets, conn) = point_frames(src, args.input, with_cells=True,
                                                           arrays=gathered)
    Delete(src)
    unknown = sorted(drop - {n for (_, n) in gathered}) if drop != "*" else []
    if unknown:
        fail("%s: --drop-arrays names %s, which no time step has" % (args.input,
                                                                     ", ".join(unknown)))
    stored, dropped = settle_arrays(gathered, len(times), args.input, drop)
    del gathered
    point_data, cell_data, bounds = array_declarations(stored, args)
    # As the stm tool and pystm.encode do: a relative bound is taken against the whole
    # series' diagonal (every frame is loaded anyway), declared to libstm as the
    # reference extent and recorded in the file with max_error_rel.
    diag = diagonal(original)
    extent = diag if args.max_error_rel and not args.max_error else 0.0
    report = write_stm(pystm, args, args.output, times, original, (types, offsets, conn),
                       stored, point_data, cell_data, bounds, extent)
    report.update({"input": args.input, "input_bytes": series_bytes(args.input),
                   "dropped_arrays": dropped, "diagonal": diag})
    return report


def write_stm(pystm, args, output, times, original, cells, stored, point_data, cell_data,
              bounds, extent):
    """Encodes one .stm file (a whole series, or one part of a partitioned dataset) with
    pystm and returns its report (sizes, what was stored, the recorded figures)."""
    types, offsets, conn = cells
    params = dict(codec=CODECS[args.codec], mode=MODES[args.mode], target_kg=args.target_kg,
                  target_motion=args.target_motion, target_sted=args.target_sted,
                  target_normal=args.target_normal, target_normal_p95=args.target_normal_p95,
                  max_error=args.max_error, max_error_rel=args.max_error_rel,
                  reference_extent=extent, omega=args.omega, quant_bits=args.quant_bits,
                  block_frames=args.block, groups=args.groups)
    missed = None
    try:
        with pystm.Encoder(output, pystm.Cells(types, offsets, conn),
                           original.shape[1], point_data=point_data, cell_data=cell_data,
                           bounds=bounds, **params) as enc:
            # Every time-varying array's frames with the positions of the same frames.
            batch = {"point": {}, "cell": {}}
            for a in stored:
                if not a["static"]:
                    batch[a["association"]][a["name"]] = a["values"]
            enc.push(original, np.asarray(times, np.float64), point_data=batch["point"],
                     cell_data=batch["cell"])
    except pystm.TargetMissedError as e:
        missed = e  # the file is complete: reported below
    except (pystm.STMError, ValueError, TypeError) as e:
        fail("cannot write %s: %s" % (output, e))
    if not os.path.isfile(output):
        fail("writing %s failed (see the message above)" % output)
    with pystm.open(output) as reader:
        stats = reader.stats
        precision = reader.input_precision
        array_stats = {(st.association, st.name): st for st in reader.array_stats}
    report = {"output": output, "frames": len(times),
              "vertices": int(original.shape[1]), "cells": int(len(types)),
              "output_bytes": os.path.getsize(output),
              # What the file holds, raw: positions in their precision, times, cells
              # and every array stored (a static one once).
              "stored_raw_bytes": int(original.nbytes + 8 * len(times) + types.nbytes +
                                      4 * (offsets.size + conn.size) +
                                      sum(a["values"].nbytes for a in stored)),
              "positions_raw_bytes": int(original.nbytes),
              "arrays_raw_bytes": int(sum(a["values"].nbytes for a in stored)),
              # Matched by association and name: the file's order is its declaration's.
              "arrays": [array_report(a, array_stats[(a["association"], a["name"])])
                         for a in stored],
              "arrays_bytes": int(sum(st.bytes for st in array_stats.values())),
              "array_error_rel": args.array_error_rel,
              "array_rms_rel": args.array_rms_rel,
              "points_dtype": str(original.dtype), "input_precision": precision,
              "reference_extent": extent, "codec": args.codec,
              "mode": args.mode, "target_kg": args.target_kg,
              "target_motion": args.target_motion, "target_sted": args.target_sted,
              "target_normal": args.target_normal,
              "target_normal_p95": args.target_normal_p95,
              "max_error_bound": args.max_error, "max_error_rel": args.max_error_rel,
              "omega": args.omega, "quant_bits": args.quant_bits, "block": args.block,
              "groups": args.groups}
    report.update(stats_report(stats))
    if missed is not None:
        report["target_missed"] = missed.detail
    return report


def pvd_pieces(pvd_path):
    """The time steps of a .pvd and the piece files of each: [(time, [file, ...])],
    sorted by time; a .pvtu (or .pvtp) step lists its pieces, a .vtu (.vtp) step is one
    piece.  Every step must have the same number of pieces (named otherwise)."""
    base = os.path.dirname(os.path.abspath(pvd_path))
    steps = {}
    for ds in ET.parse(pvd_path).getroot().iter("DataSet"):
        f, t = ds.get("file"), float(ds.get("timestep", "0"))
        if not f:
            continue
        if t in steps:
            fail("%s: time %g has two datasets (%s and %s); a partitioned dataset needs one "
                 ".pvtu or .vtu per time step" % (pvd_path, t, steps[t], f))
        steps[t] = f
    if not steps:
        fail("%s lists no DataSet" % pvd_path)
    out = []
    for t in sorted(steps):
        f = os.path.join(base, steps[t])
        ext = os.path.splitext(f)[1].lower()
        if ext in (".pvtu", ".pvtp"):
            root = ET.parse(f).getroot()
            d = os.path.dirname(f)
            pieces = [os.path.join(d, pc.get("Source")) for pc in root.iter("Piece")
                      if pc.get("Source")]
            if not pieces:
                fail("%s (time %g) lists no piece" % (steps[t], t))
        elif ext in (".vtu", ".vtp"):
            pieces = [f]
        else:
            fail("%s (time %g): a .pvd for a .pstm must list .pvtu, .pvtp, .vtu or .vtp "
                 "files" % (steps[t], t))
        if out and len(pieces) != len(out[0][1]):
            fail("%s: time %g (%s) has %d pieces where time %g has %d; every time step must "
                 "have the same pieces" % (pvd_path, t, steps[t], len(pieces), out[0][0],
                                           len(out[0][1])))
        out.append((t, pieces))
    return out


def read_piece(path):
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader
    if not os.path.isfile(path):
        fail("no such piece file: %s" % path)
    r = vtkXMLPolyDataReader() if path.lower().endswith(".vtp") else \
        vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    data = r.GetOutputDataObject(0)
    if data is None or data.GetNumberOfPoints() == 0:
        fail("%s: cannot read it, or it has no points" % path)
    return data


def encode_partitioned(args):
    """.pvd of .pvtu (or .vtu) -> a .pstm index over one .stm part per piece
    (docs/format.md, "Partitioned datasets"): the parts in OUT/OUT_<k>.stm next to
    the index, every part encoded with the whole dataset's diagonal as its reference
    extent and every float array's range over all parts as its reference range; the
    pieces' GlobalIds stored as the static int64 point array stm_global_point_ids when
    every piece has them; the index written last (a temporary file, renamed)."""
    from vtkmodules.util import numpy_support
    pystm = import_pystm(args.pystm)
    steps = pvd_pieces(args.input)
    times = [t for t, _ in steps]
    num_pieces = len(steps[0][1])
    drop = "*" if args.drop_all_arrays else set(filter(None, args.drop_arrays.split(",")))
    pieces = []  # per piece: frames, cells, stored arrays, dropped, global ids
    seen = set()  # array names met in any piece
    input_bytes = os.path.getsize(args.input)
    for k in range(num_pieces):
        frames, cells, gathered, gids = [], None, {}, []
        for step, (t, files) in enumerate(steps):
            path = files[k]
            input_bytes += os.path.getsize(path) if os.path.isfile(path) else 0
            data = read_piece(path)
            g = data.GetPointData().GetGlobalIds()
            gids.append(None if g is None else
                        (g.GetName(), numpy_support.vtk_to_numpy(g).astype(np.int64).copy()))
            gather_arrays(data, step, gathered)
            if g is not None:
                gathered.pop(("point", g.GetName() or "(unnamed)"), None)
            xyz = numpy_support.vtk_to_numpy(data.GetPoints().GetData())
            xyz = xyz.astype(np.float64 if xyz.dtype == np.float64 else np.float32)
            what = "piece %d (%s)" % (k, os.path.basename(path))
            if frames and xyz.shape != frames[0].shape:
                fail("%s: the connectivity changes at time step %d (t = %g): %d points where "
                     "step 0 has %d" % (what, step, t, xyz.shape[0], frames[0].shape[0]))
            c = cells_of(data)
            if cells is None:
                cells = c
            elif not same_cells(c, cells):
                fail("%s: the connectivity changes at time step %d (t = %g): %d cells where "
                     "step 0 has %d; a .stm file needs the same points and cells in every "
                     "time step" % (what, step, t, len(c[0]), len(cells[0])))
            frames.append(xyz.copy())
        what = "piece %d of %s" % (k, args.input)
        have = [x is not None for x in gids]
        if any(have) and not all(have):
            fail("%s has global point ids in some time steps only" % what)
        ids = None
        if all(have):
            ids = gids[0][1]
            if any(not np.array_equal(x[1], ids) for x in gids[1:]):
                fail("%s: its global point ids (%s) change between time steps"
                     % (what, gids[0][0]))
        seen.update(n for (_, n) in gathered)
        stored, dropped = settle_arrays(gathered, len(times), what, drop)
        pieces.append({"frames": np.stack(frames), "cells": cells, "stored": stored,
                       "dropped": dropped, "ids": ids})
    unknown = sorted(drop - seen) if drop != "*" else []
    if unknown:
        fail("%s: --drop-arrays names %s, which no time step has"
             % (args.input, ", ".join(unknown)))
    # Every part has the same arrays (name, association, dtype, components).
    def signature(p):
        return sorted((a["association"], a["name"], str(a["values"].dtype),
                       a["values"].shape[1:] if a["static"] else a["values"].shape[2:])
                      for a in p["stored"])
    for k, p in enumerate(pieces[1:], 1):
        if signature(p) != signature(pieces[0]):
            fail("piece %d of %s does not have the arrays of piece 0 (%s where piece 0 has "
                 "%s); every part of a .pstm needs the same arrays"
                 % (k, args.input, signature(p), signature(pieces[0])))
    with_ids = all(p["ids"] is not None for p in pieces)
    if not with_ids and any(p["ids"] is not None for p in pieces):
        fail("%s: pieces %s have global point ids (GlobalIds) and pieces %s do not; they "
             "must be in every piece or in none" % (
                 args.input, ",".join(str(k) for k, p in enumerate(pieces) if p["ids"] is not None),
                 ",".join(str(k) for k, p in enumerate(pieces) if p["ids"] is None)))
    # One error reference for every part: the diagonal of the whole dataset over all
    # frames, and each float array's range over every part and step.
    lo = np.min([p["frames"].reshape(-1, 3).astype(np.float64).min(axis=0) for p in pieces], axis=0)
    hi = np.max([p["frames"].reshape(-1, 3).astype(np.float64).max(axis=0) for p in pieces], axis=0)
    diag = float(np.linalg.norm(hi - lo))
    ranges = {}
    for a0 in pieces[0]["stored"]:
        key = (a0["association"], a0["name"])
        vals = [a["values"] for p in pieces for a in p["stored"]
                if (a["association"], a["name"]) == key]
        finite = [v[np.isfinite(v)] for v in vals] if a0["values"].dtype.kind == "f" else []
        finite = [f for f in finite if f.size]
        ranges[key] = (float(max(f.max() for f in finite).astype(np.float64) -
                             min(f.min() for f in finite).astype(np.float64))
                       if finite else 0.0)
    out = os.path.abspath(args.output)
    stem = os.path.splitext(os.path.basename(out))[0]
    folder = os.path.join(os.path.dirname(out), stem)
    os.makedirs(folder, exist_ok=True)
    reports, records, missed = [], [], []
    for k, p in enumerate(pieces):
        stored = list(p["stored"])
        if with_ids:
            stored.append({"association": "point", "name": "stm_global_point_ids",
                           "desc": "global point ids", "values": p["ids"], "static": True})
        point_data, cell_data, bounds = array_declarations(stored, args, ranges)
        rel = "%s/%s_%d.stm" % (stem, stem, k)
        rep = write_stm(pystm, args, os.path.join(os.path.dirname(out), rel), times,
                        p["frames"], p["cells"], stored, point_data, cell_data, bounds, diag)
        rep["part"] = k
        rep["path"] = rel
        reports.append(rep)
        records.append("part %d %d %s" % (p["frames"].shape[1], len(p["cells"][0]), rel))
        if rep.get("target_missed"):
            missed.append("part %d (%s): %s" % (k, rel, rep["target_missed"]))
    tmp = out + ".partial"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("# libstm partitioned dataset (docs/format.md, \"Partitioned datasets\")\n")
        f.write("# written by pvd2stm from %s\n" % os.path.basename(args.input))
        f.write("pstm 1\nparts %d\n" % len(records))
        for r in records:
            f.write(r + "\n")
    os.replace(tmp, out)
    index_bytes = os.path.getsize(out)
    report = {"input": args.input, "output": args.output, "frames": len(times),
              "parts": reports, "global_point_ids": with_ids, "diagonal": diag,
              "reference_extent": diag, "input_bytes": input_bytes, "index_bytes": index_bytes,
              "output_bytes": index_bytes + sum(r["output_bytes"] for r in reports),
              "stored_raw_bytes": sum(r["stored_raw_bytes"] for r in reports),
              "dropped_arrays": sorted({d for p in pieces for d in p["dropped"]}),
              "missed": sorted({m for r in reports for m in r.get("missed", [])})}
    if missed:
        report["target_missed"] = "; ".join(missed)
    return report


def print_partitioned_report(report):
    print("%s -> %s: %d frames, %d parts%s" % (
        report["input"], report["output"], report["frames"], len(report["parts"]),
        ", global point ids" if report["global_point_ids"] else
        " (no global point ids: parts are concatenated)"))
    for r in report["parts"]:
        print("part %d: %s: %d points, %d cells, %d bytes of %d raw (ratio %.2f), KG %s, "
              "max error %g" % (r["part"], r["path"], r["vertices"], r["cells"],
                                r["output_bytes"], r["stored_raw_bytes"],
                                r["stored_raw_bytes"] / max(r["output_bytes"], 1),
                                "n/a" if r["kg_error_percent"] is None
                                else "%.4g %%" % r["kg_error_percent"], r["max_error"]))
    print("total: %d bytes of positions, times, cells and arrays (raw) -> %d bytes (%d parts "
          "+ the index's %d; ratio %.2f); the series takes %d bytes; reference extent %g "
          "(the diagonal of the whole dataset)"
          % (report["stored_raw_bytes"], report["output_bytes"], len(report["parts"]),
             report["index_bytes"], report["stored_raw_bytes"] / max(report["output_bytes"], 1),
             report["input_bytes"], report["reference_extent"]))
    if report.get("dropped_arrays"):
        print("dropped (asked for): " + "; ".join(report["dropped_arrays"]))


def array_declarations(stored, args, ranges=None):
    """point_data, cell_data and bounds for pystm.Encoder: a time-varying array as a
    pystm.ArraySpec (its values pushed with the positions), a static one (the same in
    every step) as pystm.static(values), stored once.  Every array is exact unless
    --array-error-rel or --array-bound gives a float array a relative bound, or
    --array-rms-rel or --array-rms a relative RMS target (or both), which are declared
    with the array's range over the whole series as their reference range."""
    import pystm
    overrides = parse_array_bounds(args.array_bound)
    rms_overrides = parse_array_bounds(args.array_rms, "--array-rms", "none")
    names = {a["name"] for a in stored}
    for option, given in (("--array-bound", overrides), ("--array-rms", rms_overrides)):
        unknown = sorted(set(given) - names)
        if unknown:
            fail("%s: %s names %s, which is not an array stored"
                 % (args.input, option, ", ".join(unknown)), 2)
    decl = {"point": {}, "cell": {}}
    bounds = {}
    for a in stored:
        v = a["values"]
        comps = 1 if v.ndim == (1 if a["static"] else 2) else v.shape[-1]
        decl[a["association"]][a["name"]] = (pystm.static(v) if a["static"] else
                                             pystm.ArraySpec(v.dtype, comps))
        rel = overrides.get(a["name"], args.array_error_rel)
        rms = rms_overrides.get(a["name"], args.array_rms_rel)
        for option, given, x, what in (("--array-bound", overrides, rel, "a bound"),
                                       ("--array-rms", rms_overrides, rms, "an RMS target")):
            if a["name"] in given and v.dtype.kind != "f" and x:
                fail("%s: %s %s: %s is stored exactly (only float arrays take %s)"
                     % (args.input, option, a["name"], a["desc"], what), 2)
        lossy = v.dtype.kind == "f" and not a["static"]
        a["rel"] = rel if lossy else 0.0
        a["rms_rel"] = rms if lossy else 0.0
        a["range"] = (array_range(v) if ranges is None else
                      ranges[(a["association"], a["name"])]) if v.dtype.kind == "f" else None
        spec = ([("rel", a["rel"], a["range"])] if a["rel"] else []) + \
               ([("rms_rel", a["rms_rel"], a["range"])] if a["rms_rel"] else [])
        if spec:
            bounds[(a["association"], a["name"])] = spec[0] if len(spec) == 1 else spec
    return decl["point"], decl["cell"], bounds


def array_report(a, st):
    """One stored array in the report: what it is, its bound, bytes and errors (as
    the file records them, pystm.ArrayStats)."""
    v = a["values"]
    return {"association": a["association"], "name": a["name"], "dtype": str(v.dtype),
            "components": 1 if v.ndim == (1 if a["static"] else 2) else int(v.shape[-1]),
            "static": a["static"], "bytes": st.bytes, "raw_bytes": int(v.nbytes),
            "bits_per_value": st.bits_per_value, "bound": st.bound,
            "max_error_rel": a["rel"], "rms_error_rel": a["rms_rel"],
            "reference_range": a["range"],
            "max_error": st.max_error, "rms_error": st.rms_error,
            "exact_values": st.exact_values, "missed": st.missed}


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
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonCore import vtkPoints
    pystm = import_pystm(args.pystm)
    src = OpenDataFile(args.input)
    if src is None or src.GetXMLName() != "STMReader":
        fail("%s is not read by the STMReader plugin" % args.input)
    times = timestep_values(src)
    stem = os.path.splitext(os.path.basename(args.output))[0]
    folder = os.path.join(os.path.dirname(os.path.abspath(args.output)), stem)
    os.makedirs(folder, exist_ok=True)
    # A file of float64 input is read back in float64 by pystm (the plugin's reader
    # gives float32 points): its points replace the reader's, in the same order.
    reader = pystm.open(args.input)
    wide = reader.input_precision == 64
    arrays = reader.arrays
    if (wide or arrays) and len(reader) != len(times):
        fail("%s: the plugin reads %d time steps, pystm %d frames"
             % (args.input, len(times), len(reader)))
    files, frames = [], []
    for i, t in enumerate(times):
        src.UpdatePipeline(t)
        data = src.GetClientSideObject().GetOutputDataObject(0)
        if wide:
            xyz = reader[i]
            pts = vtkPoints()
            pts.SetData(numpy_support.numpy_to_vtk(xyz, deep=1))
            copy = data.NewInstance()
            copy.ShallowCopy(data)
            copy.SetPoints(pts)
            data = copy
        if arrays:
            # The arrays as pystm reads them, in their own dtype (replacing any the
            # plugin's reader gives under the same name).
            copy = data.NewInstance()
            copy.ShallowCopy(data)
            for arr in arrays:
                fd = copy.GetPointData() if arr.association == "point" else copy.GetCellData()
                values = np.ascontiguousarray(arr[i])
                va = numpy_support.numpy_to_vtk(values, deep=1)
                va.SetName(arr.name)
                fd.RemoveArray(arr.name)
                fd.AddArray(va)
            data = copy
        rel = "%s/%s_%06d.vtu" % (stem, stem, i)
        write_vtk_xml(data, os.path.join(os.path.dirname(os.path.abspath(args.output)), rel))
        files.append(rel)
        if args.reference:
            frames.append(numpy_support.vtk_to_numpy(data.GetPoints().GetData()).copy())
    reader.close()
    Delete(src)
    write_pvd(args.output, times, files)
    out = {"input": args.input, "output": args.output, "frames": len(times),
           "input_bytes": os.path.getsize(args.input),
           "output_bytes": series_bytes(args.output)}
    with pystm.open(args.input) as reader:
        out.update(stats_report(reader.stats))
        out["input_precision"] = reader.input_precision
        out["arrays"] = [{"association": st.association, "name": st.name,
                          "dtype": st.dtype, "components": st.components,
                          "static": st.static, "bytes": st.bytes, "bound": st.bound,
                          "max_error": st.max_error, "rms_error": st.rms_error}
                         for st in reader.array_stats]
    if args.reference:
        ref = open_pvd(args.reference)
        _, original = point_frames(ref, args.reference)
        Delete(ref)
        decoded = np.stack(frames)
        if original.shape != decoded.shape:
            fail("%s does not have the frames and points of %s" % (args.reference, args.input))
        # Against the original series, with libstm's metrics (pystm.metrics).
        out["reference"] = {"kg_error_percent": pystm.metrics.kg_error(original, decoded),
                            "max_error": pystm.metrics.max_error(original, decoded)}
        try:
            out["reference"]["motion_error_percent"] = pystm.metrics.motion_error(
                original, decoded)
        except pystm.InvalidArgumentError:
            out["reference"]["motion_error_percent"] = None  # nothing moves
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
    p.add_argument("--target-kg", type=float, default=0.0,
                   help="trajectory codec: target KG error in percent (0 = the visual "
                        "default)")
    p.add_argument("--target-motion", type=float, default=5.0,
                   help="trajectory codec: target motion error in percent (0 = off)")
    p.add_argument("--target-sted", type=float, default=0.0,
                   help="trajectory codec: target STED, a fraction (0 = off)")
    p.add_argument("--target-normal", type=float, default=0.0,
                   help="trajectory codec: mean vertex-normal error in degrees (0 = the "
                        "visual default's 1, or off beside a target)")
    p.add_argument("--target-normal-p95", type=float, default=0.0,
                   help="trajectory codec: its 95th percentile in degrees (0 = the visual "
                        "default's 3, or off beside a target)")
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
    p.add_argument("--accept-miss", action="store_true",
                   help="a complete file that misses a target is a success (a warning)")
    p.add_argument("--plugin", help="path of STMReader.so (.stm -> .pvd)")
    p.add_argument("--pystm", help="site-packages folder or virtual environment of pystm")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--drop-arrays", default="", metavar="NAME[,NAME...]",
                   help="convert without these point/cell arrays (every other array is "
                        "stored; one that cannot be is refused, naming it)")
    p.add_argument("--drop-all-arrays", action="store_true",
                   help="convert without any point or cell array")
    p.add_argument("--array-error-rel", type=float, default=0.0, metavar="X",
                   help="store every time-varying float array within X times its range "
                        "over the whole series (0 = exact, the default; integer and "
                        "static arrays are always exact)")
    p.add_argument("--array-bound", action="append", metavar="NAME=REL",
                   help="the relative bound of one float array, overriding "
                        "--array-error-rel (0 = exact); repeatable")
    p.add_argument("--array-rms-rel", type=float, default=0.0, metavar="X",
                   help="a target RMS error of X times its range over the whole series "
                        "for every time-varying float array, on every segment (0 = none, "
                        "the default); with --array-error-rel both hold")
    p.add_argument("--array-rms", action="append", metavar="NAME=REL",
                   help="the relative RMS target of one float array, overriding "
                        "--array-rms-rel (0 = none); repeatable")
    args = p.parse_args(argv)

    src_ext = os.path.splitext(args.input)[1].lower()
    dst_ext = os.path.splitext(args.output)[1].lower()
    if not os.path.isfile(args.input):
        fail("no such file: %s" % args.input)
    if src_ext == ".pvd" and dst_ext == ".pstm":
        report = encode_partitioned(args)
    elif src_ext == ".pvd" and dst_ext == ".stm":
        if args.plugin or os.environ.get("STM_PARAVIEW_PLUGIN"):
            load_plugin(args.plugin)  # not needed to encode, but asked for
        report = encode(args)
    elif src_ext == ".stm" and dst_ext == ".pvd":
        load_plugin(args.plugin)
        report = decode(args)
    else:
        p.print_usage(sys.stderr)
        print("pvd2stm: convert .pvd to .stm or .pstm, or .stm to .pvd", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report, indent=2))
    elif "parts" in report:
        print_partitioned_report(report)
    else:
        print_report(report)
    if report.get("target_missed"):
        msg = ("%s is complete and valid, but misses the %s target: %s"
               % (report["output"], " and ".join(report["missed"]) or "a",
                  report["target_missed"]))
        if not args.accept_miss:
            fail(msg + "; pass --accept-miss to accept it", EXIT_MISSED)
        print("pvd2stm: warning: " + msg, file=sys.stderr)
    return 0


def print_report(report):
    def pct(x):
        return "n/a" if x is None else "%.4g %%" % x

    print("%s -> %s: %d frames" % (report["input"], report["output"], report["frames"]))
    if "stored_raw_bytes" in report:
        # The ratio counts what was stored (issue 15: it counted dropped arrays too).
        print("size: %d bytes of positions, times, cells%s (raw) -> %d bytes (ratio "
              "%.2f); the series takes %d bytes"
              % (report["stored_raw_bytes"],
                 " and %d arrays" % len(report["arrays"]) if report.get("arrays") else "",
                 report["output_bytes"],
                 report["stored_raw_bytes"] / max(report["output_bytes"], 1),
                 report["input_bytes"]))
    else:
        print("size: %d -> %d bytes (ratio %.2f)"
              % (report["input_bytes"], report["output_bytes"],
                 report["input_bytes"] / max(report["output_bytes"], 1)))
    if report.get("dropped_arrays"):
        print("dropped (asked for): " + "; ".join(report["dropped_arrays"]))
    for a in report.get("arrays", []):
        kind = "static" if a["static"] else "time-varying"
        if a.get("bound"):
            how = ("bound %.4g (%g of its range %.6g), max error %.4g, rms %.4g"
                   % (a["bound"], a["max_error_rel"], a["reference_range"], a["max_error"],
                      a["rms_error"]) if a.get("max_error_rel")
                   else "bound %.4g, max error %.4g, rms %.4g"
                   % (a["bound"], a["max_error"], a["rms_error"]))
            if a.get("rms_error_rel"):
                how += " (target %g of its range: %.4g)" % (
                    a["rms_error_rel"], a["rms_error_rel"] * a["reference_range"])
        else:
            how = "exact"
        print("%s: %s array %s (%s x%d, %s): %d bytes%s, %s"
              % ("stored" if "raw_bytes" in a else "in the file", a["association"],
                 a["name"], a["dtype"], a["components"], kind, a["bytes"],
                 " of %d raw" % a["raw_bytes"] if "raw_bytes" in a else "", how))
    if "codec" in report:
        print("codec %s, mode %s, --target-kg %g, --target-motion %g, --target-sted %g, "
              "--target-normal %g, --target-normal-p95 %g, "
              "--max-error %g, --max-error-rel %g, --omega %g, --quant-bits %d, --block %d, "
              "--groups %d; points %s"
              % (report["codec"], report["mode"], report["target_kg"],
                 report["target_motion"], report["target_sted"], report["target_normal"],
                 report["target_normal_p95"], report["max_error_bound"],
                 report["max_error_rel"], report["omega"], report["quant_bits"],
                 report["block"], report["groups"], report["points_dtype"]))
    if not report.get("stats_recorded", True):
        print("the file records no error figures (written before format 1.2)")
    elif "max_error" in report:
        print("recorded: KG error %s, motion error %s, max error %g"
              % (pct(report["kg_error_percent"]), pct(report["motion_error_percent"]),
                 report["max_error"]), end="")
        print(" (%g of the diagonal %g)" % (report["max_error"] / report["diagonal"],
                                            report["diagonal"])
              if report.get("diagonal") else "", end="")
        print(", STED %g" % report["sted"] if report.get("sted") is not None else "")
        if report.get("missed"):
            print("missed: " + ", ".join(report["missed"]))
    ref = report.get("reference")
    if ref:
        print("against %s: KG error %s, motion error %s, max error %g"
              % ("the reference", pct(ref["kg_error_percent"]),
                 pct(ref["motion_error_percent"]), ref["max_error"]))


if __name__ == "__main__":
    sys.exit(main())
