"""Reading a ``.pvd`` series of ``.vtu`` files without ParaView (issue 15):
:func:`read_pvd` reads every step with meshio and returns a :class:`PvdSeries`
(positions, cells, times, point and cell arrays) ready for :func:`pystm.encode`.

The rules are pvd2stm's (paraview_plugin/scripts/pvd2stm.py): the points and cells
must be the same in every step; an array that cannot be stored (not a number, more
than 9 components, missing from some steps, its components or dtype changing between
steps) is refused with a ValueError naming it, unless ``drop`` names it; an array
identical in every step (byte for byte) is returned static (:func:`pystm.static`).
"""

from __future__ import annotations

import importlib
import math
import operator
import os
import re
import tempfile
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterable, Optional, Union

import numpy as np
import numpy.typing as npt

from ._arrays import Cells
from ._encode import Encoded, encode, encode_file
from ._fields import MAX_COMPONENTS, BoundsLike, Static, static

if TYPE_CHECKING:
    import pyvista  # type: ignore[import-not-found, unused-ignore]
    from vtkmodules.vtkCommonDataModel import (  # type: ignore[import-not-found, unused-ignore]
        vtkUnstructuredGrid)

__all__ = ["PvdSeries", "read_pvd", "MESHIO_CELL_TYPES", "MESHIO_NAMES", "meshio_cells"]

#: A step's array as read_pvd returns it: [F, N] / [F, N, C] values, or a
#: :class:`pystm.Static` of [N] / [N, C] values.
SeriesArray = Union[npt.NDArray[Any], Static]

#: meshio's names of the cell types libstm stores, with their VTK numbers (stm.h's
#: stm_cell_type).
MESHIO_CELL_TYPES: dict[str, int] = {
    "vertex": 1, "line": 3, "triangle": 5, "polygon": 7, "quad": 9,
    "tetra": 10, "hexahedron": 12, "wedge": 13, "pyramid": 14,
    # The fixed-size quadratic cells (format 1.5), in VTK's point order, which is
    # meshio's for these types.
    "line3": 21, "triangle6": 22, "quad8": 23, "tetra10": 24, "hexahedron20": 25,
    "wedge15": 26, "pyramid13": 27, "quad9": 28, "hexahedron27": 29, "triangle7": 34,
}

#: The other direction: meshio's name of each VTK cell type libstm stores.
MESHIO_NAMES: dict[int, str] = {v: k for k, v in MESHIO_CELL_TYPES.items()}

#: Point orders that turn meshio's cells into VTK's: meshio numbers a wedge as gmsh
#: does, its first triangle the other way round (the permutation is its own inverse).
_TO_VTK_ORDER = {"wedge": [0, 2, 1, 3, 5, 4]}

#: The VTK XML types meshio reads (and a .stm array stores), as numpy dtypes.
_VTK_XML_TYPES = {
    "Int8": np.int8, "UInt8": np.uint8, "Int16": np.int16, "UInt16": np.uint16,
    "Int32": np.int32, "UInt32": np.uint32, "Int64": np.int64, "UInt64": np.uint64,
    "Float32": np.float32, "Float64": np.float64,
}

_LINEAR_ADVICE = ("libstm stores linear cells and the fixed-size quadratic ones "
                  "(line3, triangle6, triangle7, quad8, quad9, tetra10, hexahedron20, "
                  "hexahedron27, wedge15, pyramid13): convert the others first "
                  "(ParaView's Tessellate, or keep their corner points)")


def _advice(cell_type: str) -> str:
    if cell_type == "empty":
        return "remove the empty cells first"
    if cell_type.startswith("polyhedron"):
        return "tetrahedralize the polyhedra first (ParaView's Tetrahedralize)"
    if re.search(r"\d", cell_type) or cell_type.startswith("VTK_"):
        return _LINEAR_ADVICE
    return "libstm stores vertices, lines, triangles, polygons, quads, tetrahedra, " \
           "hexahedra, wedges and pyramids, and their fixed-size quadratic versions"


def meshio_cells(cells: Cells) -> list[tuple[str, npt.NDArray[np.uint32]]]:
    """VTK cells (a :class:`pystm.Cells`, e.g. ``Reader.cells``) as meshio's cell
    blocks: a list of (meshio type name, [C, k] point ids), one block per run of
    consecutive cells of one type and size, in the cells' order, with meshio's point
    order (its linear wedge is numbered the other way round).  ``meshio.Mesh(points,
    meshio_cells(cells))`` is then the mesh, quadratic cells included.  A ValueError
    names a cell type meshio has no fixed-size block for (poly-lines)."""
    offsets = np.asarray(cells.offsets, np.int64)
    conn = np.asarray(cells.connectivity, np.uint32)
    n = len(offsets) - 1
    sizes = np.diff(offsets)
    types = (np.asarray(cells.types, np.uint8) if cells.types is not None
             else np.full(n, 7, np.uint8))
    blocks: list[tuple[str, npt.NDArray[np.uint32]]] = []
    c = 0
    while c < n:
        t, k = int(types[c]), int(sizes[c])
        e = c + 1
        while e < n and int(types[e]) == t and int(sizes[e]) == k:
            e += 1
        name = MESHIO_NAMES.get(t)
        if name is None:
            raise ValueError(f"cell {c} has the VTK type {t}, which meshio has no "
                             f"fixed-size cell block for")
        if name == "polygon" and k == 3:
            name = "triangle"
        data = conn[offsets[c]:offsets[e]].reshape(e - c, k)
        if name in _TO_VTK_ORDER:
            data = data[:, _TO_VTK_ORDER[name]]
        blocks.append((name, data))
        c = e
    return blocks


# -- the .pvd collection -------------------------------------------------------------

@dataclass(frozen=True)
class _Step:
    time: float
    file: str


def _collection(path: str) -> list[_Step]:
    """The steps of a .pvd in time order, checked: one data set per time step."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ValueError(f"{path}: not a readable .pvd (XML) file: {e}") from None
    coll = root.find("Collection")
    if root.tag != "VTKFile" or root.get("type") != "Collection" or coll is None:
        raise ValueError(f"{path}: not a .pvd collection (a VTKFile of type Collection "
                         f"holding <Collection><DataSet .../></Collection>)")
    base = os.path.dirname(os.path.abspath(path))
    entries = []
    for ds in coll.iter("DataSet"):
        name = ds.get("file")
        if not name:
            raise ValueError(f"{path}: a DataSet without a file attribute")
        entries.append((ds.get("timestep"), ds.get("part", ""), ds.get("group", ""),
                        os.path.join(base, name)))
    if not entries:
        raise ValueError(f"{path}: the collection lists no data set")
    given = [entry[0] is not None for entry in entries]
    if any(given) and not all(given):
        raise ValueError(f"{path}: some DataSet entries have a timestep and others not")
    times: list[float] = []
    for k, (stamp, _, _, file) in enumerate(entries):
        try:
            t = float(stamp) if stamp is not None else float(k)
        except ValueError:
            raise ValueError(f"{path}: DataSet {file!r} has timestep {stamp!r}, not a "
                             f"number") from None
        if not math.isfinite(t):
            raise ValueError(f"{path}: DataSet {file!r} has timestep {t!r}")
        times.append(t)
    order = sorted(range(len(entries)), key=lambda k: times[k])  # stable, as ParaView
    steps: list[_Step] = []
    for k in order:
        if steps and times[k] == steps[-1].time:
            other = next(j for j in order if times[j] == times[k])
            a, b = entries[other], entries[k]
            what = (f"parts {a[1]!r} and {b[1]!r}" if a[1] != b[1] else
                    f"groups {a[2]!r} and {b[2]!r}" if a[2] != b[2] else "the same part")
            raise ValueError(
                f"{path}: timestep {times[k]:g} has several data sets ({what}: "
                f"{os.path.basename(a[3])}, {os.path.basename(b[3])}); read_pvd reads one "
                f"unstructured grid per time step, not a partitioned series: merge the "
                f"pieces first (e.g. ParaView's Merge Blocks, then save one .vtu per step)")
        steps.append(_Step(times[k], entries[k][3]))
    return steps


# -- what a .vtu declares (its XML before the appended data) --------------------------

@dataclass
class _Declared:
    """One DataArray of a .vtu's PointData, CellData or FieldData."""

    association: str  # "point", "cell" or "field"
    name: str
    vtk_type: str
    components: int
    span: tuple[int, int]  # bytes of its element in the file

    @property
    def numeric(self) -> bool:
        return self.vtk_type in _VTK_XML_TYPES


@dataclass
class _Skeleton:
    pieces: list[tuple[int, int]] = field(default_factory=list)  # (points, cells)
    arrays: list[_Declared] = field(default_factory=list)
    head: bytes = b""


_TAG = re.compile(rb"<(/?)(Piece|PointData|CellData|FieldData|DataArray)\b([^>]*)>")
_ATTR = re.compile(rb"""([A-Za-z_][\w.-]*)\s*=\s*(?:"([^"]*)"|'([^']*)')""")
_SECTIONS = {b"PointData": "point", b"CellData": "cell", b"FieldData": "field"}


def _skeleton(path: str) -> _Skeleton:
    """The pieces and the declared arrays of a .vtu, read from its XML (up to its
    appended data): what meshio is then checked against."""
    with open(path, "rb") as f:
        raw = f.read()
    cut = raw.find(b"<AppendedData")
    head = raw if cut < 0 else raw[:cut]
    sk = _Skeleton(head=head)
    section: Optional[str] = None
    for m in _TAG.finditer(head):
        closing, tag, attrs = m.group(1), m.group(2), m.group(3)
        selfclosing = attrs.rstrip().endswith(b"/")
        a = {k.decode(): (v1 if v1 is not None else v2 or b"").decode("utf-8", "replace")
             for k, v1, v2 in _ATTR.findall(attrs)}
        if tag in _SECTIONS:
            section = None if closing or selfclosing else _SECTIONS[tag]
        elif tag == b"Piece" and not closing:
            try:
                sk.pieces.append((int(a.get("NumberOfPoints", "0")),
                                  int(a.get("NumberOfCells", "0"))))
            except ValueError:
                raise ValueError(f"{path}: a Piece with a bad point or cell count") from None
        elif tag == b"DataArray" and not closing and section is not None:
            end = m.end()
            if not selfclosing:
                close = head.find(b"</DataArray>", end)
                end = len(head) if close < 0 else close + len(b"</DataArray>")
            try:
                comps = int(a.get("NumberOfComponents") or "1")
            except ValueError:
                comps = 0
            sk.arrays.append(_Declared(section, a.get("Name", ""), a.get("type", "?"),
                                       comps, (m.start(), end)))
    return sk


def _meshio() -> Any:
    try:
        return importlib.import_module("meshio")
    except ImportError as e:
        raise ImportError("pystm.read_pvd reads the .vtu files with meshio, which is not "
                          "installed: pip install meshio (or pip install 'pystm[io]')"
                          ) from e


def _read_vtu(meshio: Any, path: str, sk: _Skeleton, tmp: list[str], where: str) -> Any:
    """meshio's Mesh of a .vtu (a ValueError saying so when meshio fails on it)."""
    try:
        return _meshio_read(meshio, path, sk, tmp)
    except OSError:
        raise
    except Exception as e:  # meshio's ReadError, or a KeyError on a cell it lacks
        raise ValueError(f"{where}: meshio cannot read it ({type(e).__name__}: {e}); "
                         f"meshio lacks some VTK cell types (pixels, voxels, triangle "
                         f"strips, poly-lines) that pvd2stm (ParaView) reads") from e


def _meshio_read(meshio: Any, path: str, sk: _Skeleton, tmp: list[str]) -> Any:
    """meshio refuses a whole file for one array it cannot read (strings, bits): such
    arrays, already dropped or refused by the caller, are cut from a temporary copy
    that meshio reads instead."""
    cut = [d for d in sk.arrays if not d.numeric]
    if not cut:
        return meshio.read(path, file_format="vtu")
    with open(path, "rb") as f:
        raw = f.read()
    pieces, last = [], 0
    for d in sorted(cut, key=lambda d: d.span):
        pieces.append(raw[last:d.span[0]])
        last = d.span[1]
    pieces.append(raw[last:])
    if not tmp:
        tmp.append(tempfile.mkdtemp(prefix="pystm-pvd-"))
    copy = os.path.join(tmp[0], "step.vtu")
    with open(copy, "wb") as f:
        f.write(b"".join(pieces))
    return meshio.read(copy, file_format="vtu")


# -- cells ---------------------------------------------------------------------------

def _cells_of(blocks: Any, path: str) -> Cells:
    """meshio's cell blocks (in the file's order) as VTK (types, offsets,
    connectivity), refusing, by name, any type libstm does not store."""
    types, sizes, conns = [], [], []
    for b in blocks:
        name = str(b.type)
        data = np.asarray(b.data)
        if name not in MESHIO_CELL_TYPES:
            raise ValueError(f"{path}: {len(data)} cells of the meshio type {name!r}, "
                             f"which libstm does not store; {_advice(name)}")
        if data.ndim != 2:
            raise ValueError(f"{path}: meshio's {name!r} cells are not a [C, k] array")
        if name in _TO_VTK_ORDER:
            data = data[:, _TO_VTK_ORDER[name]]
        types.append(np.full(len(data), MESHIO_CELL_TYPES[name], np.uint8))
        sizes.append(np.full(len(data), data.shape[1], np.int64))
        conns.append(data.reshape(-1))
    if not types:
        return Cells(np.zeros(0, np.uint8), np.zeros(1, np.uint32), np.zeros(0, np.uint32))
    conn = np.concatenate(conns)
    if conn.size and (conn.min() < 0 or conn.max() > np.iinfo(np.uint32).max):
        raise ValueError(f"{path}: a cell uses a point id out of range")
    offsets = np.concatenate([[0], np.cumsum(np.concatenate(sizes))])
    return Cells(np.concatenate(types), offsets.astype(np.uint32), conn.astype(np.uint32))


def _same_cells(a: Cells, b: Cells) -> bool:
    if (a.types is None) != (b.types is None):
        return False
    if a.types is not None and b.types is not None and \
            not np.array_equal(a.types, b.types):
        return False
    return bool(np.array_equal(a.offsets, b.offsets) and
                np.array_equal(a.connectivity, b.connectivity))


# -- arrays --------------------------------------------------------------------------

@dataclass
class _Gathered:
    association: str
    name: str
    desc: str
    steps: dict[int, npt.NDArray[Any]] = field(default_factory=dict)
    problem: Optional[str] = None


def _native(values: Any, tuples: int) -> npt.NDArray[Any]:
    """meshio's values as a native-order [N] (one component) or [N, C] array."""
    arr = np.asarray(values)
    if arr.dtype.byteorder not in ("=", "|"):
        arr = arr.astype(arr.dtype.newbyteorder("="))
    arr = arr.reshape(tuples, -1) if arr.ndim != 1 else arr
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr.reshape(tuples)
    return np.ascontiguousarray(arr)


def _describe(d: _Declared) -> str:
    comps = f", {d.components} components" if d.components != 1 else ""
    return f"{d.association} array {d.name!r} ({d.vtk_type}{comps})"


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _settle(gathered: dict[tuple[str, str], _Gathered], num_steps: int, path: str,
            make_static: bool) -> tuple[dict[str, SeriesArray], dict[str, SeriesArray]]:
    """The arrays to return, by association, from every step's values; any array that
    cannot be stored is refused (one ValueError naming every such array)."""
    out: dict[str, dict[str, SeriesArray]] = {"point": {}, "cell": {}}
    problems: list[str] = []
    names: list[str] = []
    for (assoc, name), g in gathered.items():
        steps = g.steps
        problem = g.problem
        if problem is None and len(steps) < num_steps:
            missing = [i for i in range(num_steps) if i not in steps]
            shown = ", ".join(str(i) for i in missing[:5]) + (", ..." if len(missing) > 5
                                                                else "")
            problem = (f"missing from {'time steps' if len(missing) > 1 else 'time step'} "
                       f"{shown} (present in {len(steps)} of {num_steps})")
        if problem is None:
            first = steps[0]
            for i in range(1, num_steps):
                v = steps[i]
                if v.shape[1:] != first.shape[1:]:
                    c0 = first.shape[1] if first.ndim > 1 else 1
                    c1 = v.shape[1] if v.ndim > 1 else 1
                    problem = (f"has {_plural(c0, 'component')} at time step 0 and {c1} "
                               f"at time step {i}")
                    break
                if v.dtype != first.dtype:
                    problem = f"is {first.dtype} at time step 0 and {v.dtype} at time step {i}"
                    break
        if problem is not None:
            problems.append(f"{g.desc} {problem}")
            names.append(name)
            continue
        values = np.stack([steps[i] for i in range(num_steps)])
        flat = values.reshape(num_steps, -1).view(np.uint8) if values.size else None
        same = flat is not None and bool((flat == flat[0]).all())
        out[assoc][name] = static(values[0].copy()) if make_static and same else values
    if problems:
        them = "it" if len(problems) == 1 else "them"
        raise ValueError(
            f"{path}: {'this array' if len(problems) == 1 else 'these arrays'} cannot be "
            f"stored in a .stm file: {'; '.join(problems)}; pass drop="
            f"{tuple(dict.fromkeys(names))!r} to read the series without {them}")
    return out["point"], out["cell"]


# -- the series ----------------------------------------------------------------------

@dataclass
class PvdSeries:
    """A ``.pvd`` series read by :func:`read_pvd`, in the layout :func:`pystm.encode`
    takes.

    Attributes:
        path: the ``.pvd`` file.
        files: the ``.vtu`` file of every step, in time order.
        verts: the points of every step, [F, V, 3]: float64 when the files' points are
            float64, float32 when they are float32 (any other type as float64).
        cells: the cells of every step (the same in each) as a VTK
            (types, offsets, connectivity) :class:`pystm.Cells` triple.
        times: the steps' timesteps, float64 [F], increasing.
        point_data: the point arrays by name: [F, V, C] (or [F, V] for one component)
            in the files' dtype (native byte order), or a :class:`pystm.Static` of
            [V, C] / [V] values for an array identical in every step (see
            :func:`read_pvd`'s ``static``).
        cell_data: the cell arrays, as ``point_data`` with one tuple per cell.
        dropped: the arrays left out as ``drop`` asked, as ``(association, name)``
            pairs (association ``"point"``, ``"cell"`` or ``"field"``).
    """

    path: str
    files: tuple[str, ...]
    verts: Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]
    cells: Cells
    times: npt.NDArray[np.float64]
    point_data: dict[str, SeriesArray]
    cell_data: dict[str, SeriesArray]
    dropped: tuple[tuple[str, str], ...] = ()

    @property
    def num_frames(self) -> int:
        """F, the number of steps."""
        return int(self.verts.shape[0])

    @property
    def num_vertices(self) -> int:
        """V, the points of each step."""
        return int(self.verts.shape[1])

    @property
    def num_cells(self) -> int:
        """The cells of each step."""
        return len(self.cells.offsets) - 1

    def array(self, name: str, association: str = "point") -> npt.NDArray[Any]:
        """The values of one array at every step, [F, N, C] (or [F, N]), a static one
        repeated (a read-only broadcast view)."""
        if association not in ("point", "cell"):
            raise ValueError(f"association must be 'point' or 'cell', not {association!r}")
        arrays = self.point_data if association == "point" else self.cell_data
        if name not in arrays:
            raise KeyError(f"no {association} array {name!r}; the {association} arrays "
                           f"are: {', '.join(arrays) or 'none'}")
        v = arrays[name]
        if isinstance(v, Static):
            one = np.asarray(v.values)
            return np.broadcast_to(one, (self.num_frames,) + one.shape)
        return v

    def frame(self, step: int) -> tuple[npt.NDArray[Any], dict[str, npt.NDArray[Any]],
                                        dict[str, npt.NDArray[Any]]]:
        """Step ``step``'s (negative counts from the end) points [V, 3], point arrays
        and cell arrays ([N, C] or [N] each, static ones included)."""
        f = self.num_frames
        step = operator.index(step)
        if not -f <= step < f:
            raise IndexError(f"step {step} is out of range for {f} steps")
        step %= f
        def one(arrays: dict[str, SeriesArray]) -> dict[str, npt.NDArray[Any]]:
            return {k: np.asarray(v.values) if isinstance(v, Static) else v[step]
                    for k, v in arrays.items()}
        return self.verts[step], one(self.point_data), one(self.cell_data)

    def encode(self, *, bounds: BoundsLike = None, accept_miss: bool = False,
               **params: Any) -> Encoded:
        """:func:`pystm.encode` of the whole series (positions, cells, times and every
        array; ``bounds`` and the codec parameters as there)."""
        return encode(self.verts, self.cells, self.times, point_data=self.point_data,
                      cell_data=self.cell_data, bounds=bounds, accept_miss=accept_miss,
                      **params)

    def encode_file(self, path: Union[str, "os.PathLike[str]"], *,
                    bounds: BoundsLike = None, accept_miss: bool = False,
                    **params: Any) -> int:
        """:func:`pystm.encode_file` of the whole series into ``path``; returns the
        bytes written."""
        return encode_file(path, self.verts, self.cells, self.times,
                           point_data=self.point_data, cell_data=self.cell_data,
                           bounds=bounds, accept_miss=accept_miss, **params)

    def to_vtk(self, step: int) -> "vtkUnstructuredGrid":
        """Step ``step`` as a ``vtkUnstructuredGrid`` (VTK's ``vtk`` package), as
        :meth:`pystm.Reader.to_vtk` makes one."""
        from ._vtk import grid
        points, pd, cd = self.frame(step)
        return grid(points, self.cells, pd, cd)

    def to_pyvista(self, step: int) -> "pyvista.UnstructuredGrid":
        """Step ``step`` as a ``pyvista.UnstructuredGrid`` (see :meth:`to_vtk`)."""
        from ._vtk import pyvista_grid
        points, pd, cd = self.frame(step)
        return pyvista_grid(points, self.cells, pd, cd)

    def __repr__(self) -> str:
        def names(arrays: dict[str, SeriesArray]) -> str:
            return ", ".join(k + (" (static)" if isinstance(v, Static) else "")
                             for k, v in arrays.items()) or "none"
        return (f"<pystm.PvdSeries {self.path!r}: {self.num_frames} steps, "
                f"{self.num_vertices} points ({self.verts.dtype}), {self.num_cells} cells; "
                f"point data {names(self.point_data)}; cell data {names(self.cell_data)}>")


def _drop_set(drop: Union[str, Iterable[str], None]) -> Union[str, set[str]]:
    if drop is None:
        return set()
    if isinstance(drop, str):
        return "*" if drop == "*" else {drop}
    names = set()
    for n in drop:
        if not isinstance(n, str):
            raise TypeError(f"drop: array names are str, not {type(n).__name__} ({n!r})")
        names.add(n)
    return names


def read_pvd(path: Union[str, "os.PathLike[str]"], *,
             drop: Union[str, Iterable[str], None] = (), static: bool = True) -> PvdSeries:
    """Read a ``.pvd`` collection of ``.vtu`` files (one unstructured grid per time
    step) with meshio, without ParaView or VTK.

    The steps are taken in timestep order (a ``.pvd`` without timesteps: in the
    listed order, times 0, 1, 2, ...).  Points keep their precision (float64 stays
    float64), cells become VTK (types, offsets, connectivity) triples and arrays keep
    their dtype.  Refused with a ValueError naming what (nothing is left out in
    silence): several data sets at one timestep (a partitioned series) or a ``.vtu``
    of several pieces; points or cells that change between steps; a cell type libstm
    does not store (Lagrange and other variable-order cells, polyhedra; the fixed-size
    quadratic cells ``line3`` ... ``triangle7`` are stored; also any cell meshio cannot read,
    such as VTK voxels or poly-lines); a point or cell array that is not a number
    (strings, bits), has more than 9 components, is missing from some steps, or
    changes its component count or dtype; unless ``drop`` names it.

    Args:
        path: the ``.pvd`` file; its ``file`` entries are relative to its folder.
        drop: names of arrays to leave out (point, cell or field data), or ``"*"``
            for every array.  A name no step has is a ValueError.
        static: True (the default): an array whose values are the same bytes at
            every step (NaN payloads and -0.0 included) is returned as
            ``pystm.static(values)`` with one step's [N, C] / [N] values, so the
            encoder stores it once (with one step, every array is).  False: every
            array is [F, N, C] / [F, N].

    Field data (per-step values such as ``TimeValue``) has no place in a ``.stm``
    file and is not returned: a ``TimeValue`` equal to the step's timestep is the
    times themselves; any other field array gets a UserWarning naming it, unless
    ``drop`` names it.

    Raises ImportError (with the pip command) when meshio is not installed.
    """
    meshio = _meshio()
    path = os.fsdecode(os.fspath(path))
    drops = _drop_set(drop)
    steps = _collection(path)
    for s in steps:
        if not s.file.lower().endswith(".vtu"):
            raise ValueError(f"{path}: step {os.path.basename(s.file)} is not a .vtu file; "
                             f"read_pvd reads unstructured grids (.vtu)")

    def dropped_name(name: str) -> bool:
        return drops == "*" or name in drops

    frames: list[npt.NDArray[Any]] = []
    cells: Optional[Cells] = None
    gathered: dict[tuple[str, str], _Gathered] = {}
    dropped: dict[tuple[str, str], None] = {}
    seen_names: set[str] = set()
    field_left: dict[str, None] = {}
    tmp: list[str] = []
    try:
        for i, s in enumerate(steps):
            where = f"{path}: step {i} ({os.path.basename(s.file)}, t = {s.time:g})"
            sk = _skeleton(s.file)
            if len(sk.pieces) != 1:
                raise ValueError(f"{where} holds {len(sk.pieces)} pieces; read_pvd reads one "
                                 f"piece per .vtu (merge the pieces first)")
            npoints, ncells = sk.pieces[0]
            for d in sk.arrays:
                seen_names.add(d.name)
            m = _read_vtu(meshio, s.file, sk, tmp, where)
            pts = np.asarray(m.points)
            if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] != npoints:
                raise ValueError(f"{where}: meshio read points of shape {list(pts.shape)} "
                                 f"where the file declares {npoints} points")
            if pts.shape[0] == 0:
                raise ValueError(f"{where} has no points")
            kind = pts.dtype.kind == "f" and pts.dtype.itemsize
            pts = pts.astype(np.float32 if kind == 4 else np.float64, copy=False)
            c = _cells_of(m.cells, where)
            if len(c.offsets) - 1 != ncells:
                raise ValueError(
                    f"{where}: meshio read {len(c.offsets) - 1} of the file's {ncells} cells; "
                    f"it skips cell types it does not know (VTK poly-lines 4, triangle "
                    f"strips 6, voxels 11, ...), which pvd2stm (ParaView) reads")
            if frames and pts.shape != frames[0].shape:
                raise ValueError(f"{where} has {pts.shape[0]} points where step 0 has "
                                 f"{frames[0].shape[0]}; a .stm file needs the same points "
                                 f"and cells in every step")
            if cells is None:
                cells = c
            elif not _same_cells(c, cells):
                raise ValueError(f"{where}: the cells differ from step 0's ({ncells} cells, "
                                 f"step 0 {len(cells.offsets) - 1}); a .stm file needs the "
                                 f"same points and cells in every step")
            frames.append(pts)
            read = {"point": m.point_data, "cell": m.cell_data, "field": m.field_data}
            for d in sk.arrays:
                key = (d.association, d.name)
                if dropped_name(d.name):
                    dropped[key] = None
                    continue
                if d.association == "field":
                    value = read["field"].get(d.name)
                    if d.name == "TimeValue" and value is not None and \
                            np.size(value) == 1 and \
                            math.isclose(float(np.ravel(value)[0]), s.time, rel_tol=1e-9,
                                         abs_tol=1e-300):
                        continue
                    field_left[d.name] = None
                    continue
                g = gathered.setdefault(key, _Gathered(d.association, d.name, _describe(d)))
                if not d.numeric:
                    g.problem = f"of the VTK type {d.vtk_type}: only numbers can be stored"
                    continue
                if not 1 <= d.components <= MAX_COMPONENTS:
                    g.problem = (f"has {d.components} components; a .stm array has 1 to "
                                 f"{MAX_COMPONENTS}")
                    continue
                if d.name not in read[d.association]:
                    raise ValueError(f"{where}: meshio did not read the {g.desc}")
                value = read[d.association][d.name]
                if d.association == "cell":
                    value = np.concatenate([np.asarray(b) for b in value]) if len(value) \
                        else np.zeros(0, _VTK_XML_TYPES[d.vtk_type])
                    tuples = ncells
                else:
                    tuples = npoints
                try:
                    g.steps[i] = _native(value, tuples)
                except ValueError:
                    raise ValueError(f"{where}: the {g.desc} does not hold one tuple per "
                                     f"{'point' if d.association == 'point' else 'cell'}"
                                     ) from None
    finally:
        for folder in tmp:
            for name in os.listdir(folder):
                os.remove(os.path.join(folder, name))
            os.rmdir(folder)
    if drops != "*":
        unknown = sorted(set(drops) - seen_names)
        if unknown:
            raise ValueError(f"{path}: drop names {', '.join(map(repr, unknown))}, which no "
                             f"step has")
    if field_left:
        names = tuple(field_left)
        warnings.warn(f"{path}: field data {', '.join(map(repr, names))} is not read (a "
                      f".stm file holds point and cell arrays); pass drop={names!r} to "
                      f"leave it out without this warning", UserWarning, stacklevel=2)
    point_data, cell_data = _settle(gathered, len(steps), path, static)
    assert cells is not None
    verts = np.stack(frames)
    return PvdSeries(path, tuple(s.file for s in steps), verts, cells,
                     np.asarray([s.time for s in steps], np.float64), point_data,
                     cell_data, tuple(dropped))
