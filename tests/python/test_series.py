"""pystm.read_pvd (a .pvd series of .vtu files read with meshio, issue 15) and the
hand-off of a frame to VTK and PyVista (Reader.to_vtk / to_pyvista, PvdSeries.to_vtk
/ to_pyvista).

Checked against what is known independently: the CalculiX beam of
../shared/data/fields/beam against test_fields' own reader of its .vtu files, and
small series written here, with meshio or as ASCII .vtu files written by hand in
VTK's layout (so that meshio's cell conventions, such as its wedge order, are checked
against VTK's, not against meshio's).  Round trips compare values: read_pvd, encode,
open, then every array bit for bit, the cells id for id and the points within the
error the file records.  The refusals name what they refuse."""

from __future__ import annotations

import os
import sys
import time
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np
import pytest

import pystm
from conftest import DATA_DIR

meshio = pytest.importorskip("meshio", reason="read_pvd needs meshio (pip install meshio)")

DTYPES = [np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.int64,
          np.uint64, np.float32, np.float64]

_VTK_NAMES = {np.dtype(np.int8): "Int8", np.dtype(np.uint8): "UInt8",
              np.dtype(np.int16): "Int16", np.dtype(np.uint16): "UInt16",
              np.dtype(np.int32): "Int32", np.dtype(np.uint32): "UInt32",
              np.dtype(np.int64): "Int64", np.dtype(np.uint64): "UInt64",
              np.dtype(np.float32): "Float32", np.dtype(np.float64): "Float64"}


# -- writing series ------------------------------------------------------------------

def _pvd(folder: Path, files: Sequence[str], times: Optional[Sequence[float]] = None,
         parts: Optional[Sequence[int]] = None, name: str = "series.pvd") -> Path:
    rows = []
    for k, f in enumerate(files):
        t = "" if times is None else f' timestep="{times[k]!r}"'
        p = 0 if parts is None else parts[k]
        rows.append(f'<DataSet{t} group="" part="{p}" file="{f}"/>')
    path = folder / name
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
                    'byte_order="LittleEndian"><Collection>' + "".join(rows) +
                    "</Collection></VTKFile>\n")
    return path


def _meshio_series(folder: Path, points: np.ndarray, cells: list[tuple[str, np.ndarray]],
                   times: Sequence[float], point_data: Optional[list[dict[str, Any]]] = None,
                   cell_data: Optional[list[dict[str, Any]]] = None) -> Path:
    """One .vtu per step written by meshio (zlib, binary), and their .pvd."""
    files = []
    for k in range(len(times)):
        m = meshio.Mesh(points[k], cells,
                        point_data=point_data[k] if point_data else None,
                        cell_data=cell_data[k] if cell_data else None)
        name = f"step_{k:03d}.vtu"
        meshio.write(folder / name, m, file_format="vtu")
        files.append(name)
    return _pvd(folder, files, times)


def _text(values: Any) -> str:
    arr = np.asarray(values)
    if arr.dtype.kind == "f":
        return " ".join(repr(float(v)) for v in arr.ravel())
    return " ".join(str(int(v)) for v in arr.ravel())


def _data_array(name: str, values: Any, vtk_type: Optional[str] = None,
                components: Optional[int] = None) -> str:
    arr = np.asarray(values)
    t = vtk_type or _VTK_NAMES[arr.dtype]
    c = components if components is not None else (arr.shape[1] if arr.ndim > 1 else 1)
    text = values if isinstance(values, str) else _text(arr)
    return (f'<DataArray type="{t}" Name="{name}" NumberOfComponents="{c}" '
            f'format="ascii">{text}</DataArray>')


def _ascii_vtu(path: Path, points: np.ndarray, types: Sequence[int],
               cells: Sequence[Sequence[int]], point_arrays: Sequence[str] = (),
               cell_arrays: Sequence[str] = (), field_arrays: Sequence[str] = (),
               pieces: int = 1) -> None:
    """A .vtu in VTK's own layout, ASCII, written by hand: cells as VTK point lists
    with their VTK types, arrays as _data_array elements."""
    conn = [i for c in cells for i in c]
    ends = np.cumsum([len(c) for c in cells])
    piece = (f'<Piece NumberOfPoints="{len(points)}" NumberOfCells="{len(cells)}">'
             f'<PointData>{"".join(point_arrays)}</PointData>'
             f'<CellData>{"".join(cell_arrays)}</CellData>'
             f'<Points>{_data_array("Points", points)}</Points>'
             f'<Cells>{_data_array("connectivity", np.asarray(conn, np.int64))}'
             f'{_data_array("offsets", np.asarray(ends, np.int64))}'
             f'{_data_array("types", np.asarray(types, np.uint8))}</Cells></Piece>')
    field = f"<FieldData>{''.join(field_arrays)}</FieldData>" if field_arrays else ""
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" '
                    'version="1.0" byte_order="LittleEndian" header_type="UInt64">'
                    f"<UnstructuredGrid>{field}{piece * pieces}</UnstructuredGrid>"
                    "</VTKFile>\n")


def _grid(n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid of points (z = 0) and its quads [C, 4] in VTK order."""
    x, y = np.meshgrid(np.arange(n, dtype=np.float64), np.arange(n, dtype=np.float64))
    pts = np.stack([x, y, np.zeros_like(x)], -1).reshape(-1, 3)
    quads = np.asarray([(i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j)
                        for i in range(n - 1) for j in range(n - 1)], np.int64)
    return pts, quads


def _moving(pts: np.ndarray, steps: int, dtype: Any = np.float64) -> np.ndarray:
    out = [pts + np.array([0, 0, 0.1 * k]) * pts[:, :1] for k in range(steps)]
    return np.asarray(out, dtype=dtype)


def _read(pvd: Path, **kw: Any) -> pystm.PvdSeries:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing unexpected: no field data here
        return pystm.read_pvd(pvd, **kw)


# -- the beam ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def beam_pvd() -> Path:
    pvd = DATA_DIR / "fields" / "beam" / "beam.pvd"
    if not pvd.is_file():
        pytest.skip(f"shared data set fields/beam not found under {DATA_DIR}")
    return pvd


@pytest.fixture(scope="module")
def beam_series(beam_pvd: Path) -> pystm.PvdSeries:
    t0 = time.perf_counter()
    with pytest.warns(UserWarning, match="field data 'ccx_increment' is not read"):
        s = pystm.read_pvd(beam_pvd)
    print(f"read_pvd of the beam: {time.perf_counter() - t0:.2f} s")
    return s


def test_beam_as_read_independently(beam_series: pystm.PvdSeries, beam_pvd: Path) -> None:
    from test_fields import _beam_cells, _vtu_arrays
    s = beam_series
    steps = [beam_pvd.parent / f"beam_{k:04d}.vtu" for k in range(40)]
    want = [_vtu_arrays(p) for p in steps]
    assert s.verts.dtype == np.float64 and s.verts.shape == (40, 3969, 3)
    assert s.verts.tobytes() == np.stack([w["__points__"] for w in want]).tobytes()
    cells = _beam_cells(steps[0])
    assert s.num_cells == 2880 and set(s.cells.types.tolist()) == {12}  # type: ignore[union-attr]
    for got, exp in zip(s.cells, cells):
        assert np.array_equal(got, exp)
    assert s.times.dtype == np.float64
    stamps = [float(d.get("timestep", "nan")) for d in ET.parse(beam_pvd).iter("DataSet")]
    assert np.array_equal(s.times, stamps)
    assert np.allclose(s.times, 0.0006 * np.arange(1, 41), rtol=1e-12, atol=0)
    assert [Path(f).name for f in s.files] == [p.name for p in steps]
    assert list(s.point_data) == ["U", "VELO", "S", "E", "RF", "ERROR"]
    assert s.cell_data == {} and s.dropped == ()
    for name, values in s.point_data.items():
        assert isinstance(values, np.ndarray), name  # every array moves
        exp = np.stack([w[name] for w in want])
        assert values.dtype == np.float64 and values.shape == exp.shape, name
        assert values.tobytes() == exp.tobytes(), name
    assert s.point_data["S"].shape == (40, 3969, 6)  # type: ignore[union-attr]
    assert s.point_data["ERROR"].shape == (40, 3969)  # type: ignore[union-attr]


def test_beam_drop_silences_the_field_data(beam_pvd: Path) -> None:
    s = _read(beam_pvd, drop=("ccx_increment", "S", "E"))
    assert list(s.point_data) == ["U", "VELO", "RF", "ERROR"]
    assert set(s.dropped) == {("field", "ccx_increment"), ("point", "S"), ("point", "E")}


def test_beam_encode_round_trip(beam_series: pystm.PvdSeries, tmp_path: Path) -> None:
    s = beam_series
    out = tmp_path / "beam.stm"
    t0 = time.perf_counter()
    size = pystm.encode_file(out, s.verts, s.cells, s.times, point_data=s.point_data,
                             cell_data=s.cell_data)
    print(f"encode_file of the beam: {time.perf_counter() - t0:.2f} s, {size} bytes")
    with pystm.open(out) as r:
        assert r.dtype == np.float64 and len(r) == 40
        assert np.array_equal(r.times, s.times)
        for got, exp in zip(r.cells, s.cells):
            assert np.array_equal(got, exp)
        for name, values in s.point_data.items():
            assert isinstance(values, np.ndarray)
            assert r.point_data[name][:].tobytes() == values.tobytes(), name
        err = np.abs(r[:] - s.verts).max()
        assert err <= r.stats.max_error * (1 + 1e-9)


def test_beam_to_vtk_and_pyvista(beam_series: pystm.PvdSeries, tmp_path: Path) -> None:
    pytest.importorskip("vtkmodules", reason="the hand-off to VTK needs vtk")
    s = beam_series
    out = tmp_path / "beam.stm"
    s.encode_file(out, max_error=1e-3)
    with pystm.open(out) as r:
        for frame in (0, 17, -1):
            _check_vtk(r.to_vtk(frame), r[frame], r.cells, _arrays_at(r, frame, "point"),
                       {})
        pv = pytest.importorskip("pyvista", reason="the hand-off to PyVista needs pyvista")
        g = r.to_pyvista(7)
        assert isinstance(g, pv.UnstructuredGrid)
        assert g.points.dtype == np.float64 and np.array_equal(g.points, r[7])
        assert np.array_equal(g.celltypes, np.full(2880, 12, np.uint8))
        assert np.array_equal(g.cell_connectivity, r.cells.connectivity)
        offsets = g.cell_offsets if hasattr(g, "cell_offsets") else g.offset
        assert np.array_equal(offsets, r.cells.offsets)
        assert list(g.point_data) == list(s.point_data)
        for name in s.point_data:
            assert g.point_data[name].dtype == np.float64
            assert np.array_equal(g.point_data[name], s.point_data[name][7]), name  # type: ignore[index]
    assert np.abs(g.points - s.verts[7]).max() <= 1e-3
    # A series' own step, without a .stm in between.
    _check_vtk(s.to_vtk(3), s.verts[3], s.cells, s.frame(3)[1], {})


# -- the checks of a VTK grid --------------------------------------------------------

def _arrays_at(r: pystm.Reader, frame: int, assoc: str) -> dict[str, np.ndarray]:
    arrays = r.point_data if assoc == "point" else r.cell_data
    return {k: a[frame] for k, a in arrays.items()}


def _check_vtk(g: Any, points: np.ndarray, cells: pystm.Cells,
               point_data: dict[str, np.ndarray], cell_data: dict[str, np.ndarray]) -> None:
    """A vtkUnstructuredGrid against the points, cells and arrays it should hold,
    read back through VTK's own numpy_support (dtypes compared, values bit for bit)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid
    assert isinstance(g, vtkUnstructuredGrid)
    pts = vtk_to_numpy(g.GetPoints().GetData())
    assert pts.dtype == points.dtype and pts.tobytes() == np.ascontiguousarray(points).tobytes()
    n = len(cells.offsets) - 1
    assert g.GetNumberOfCells() == n
    if n:
        types = g.GetCellTypes() if hasattr(g, "GetCellTypes") else g.GetCellTypesArray()
        assert np.array_equal(vtk_to_numpy(types), cells.types)
        assert np.array_equal(vtk_to_numpy(g.GetCells().GetOffsetsArray()), cells.offsets)
        assert np.array_equal(vtk_to_numpy(g.GetCells().GetConnectivityArray()),
                              cells.connectivity)
    for fd, want in ((g.GetPointData(), point_data), (g.GetCellData(), cell_data)):
        assert fd.GetNumberOfArrays() == len(want)
        assert [fd.GetArrayName(i) for i in range(fd.GetNumberOfArrays())] == list(want)
        for name, values in want.items():
            got = vtk_to_numpy(fd.GetArray(name))
            assert got.dtype == values.dtype, name
            assert got.shape == values.shape, name
            assert got.tobytes() == np.ascontiguousarray(values).tobytes(), name


# -- small series written here -------------------------------------------------------

def _typed_series(tmp_path: Path, steps: int = 4
                  ) -> tuple[Path, np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A quad grid and triangles, with every dtype as point and cell data, some
    static, some time-varying: (pvd, points [F, V, 3], point arrays, cell arrays),
    the arrays [F, N] or [F, N, C]."""
    rng = np.random.default_rng(3)
    pts, quads = _grid(4)
    tris = np.asarray([(0, 5, 4), (5, 10, 9)], np.int64)
    ncells = len(quads) + len(tris)
    verts = _moving(pts, steps)
    pdata: dict[str, np.ndarray] = {}
    cdata: dict[str, np.ndarray] = {}
    for k, dt in enumerate(DTYPES):
        info = np.iinfo(dt) if np.dtype(dt).kind in "iu" else None
        lo, hi = (info.min, info.max) if info else (-1e3, 1e3)
        shape_p = (steps, len(pts)) + ((3,) if k % 2 else ())
        shape_c = (steps, ncells) + (() if k % 2 else (2,))
        if info:
            p = rng.integers(lo, hi, shape_p, dtype=dt, endpoint=True)
            c = rng.integers(lo, hi, shape_c, dtype=dt, endpoint=True)
        else:
            p = rng.uniform(lo, hi, shape_p).astype(dt)
            c = rng.uniform(lo, hi, shape_c).astype(dt)
        if k % 3 == 0:
            p[:] = p[0]  # static point array
        if k % 4 == 1:
            c[:] = c[0]  # static cell array
        pdata[f"p_{np.dtype(dt).name}"] = p
        cdata[f"c_{np.dtype(dt).name}"] = c
    nq = len(quads)
    pvd = _meshio_series(
        tmp_path, verts, [("quad", quads), ("triangle", tris)], [0.5 * k for k in range(steps)],
        point_data=[{n: v[k] for n, v in pdata.items()} for k in range(steps)],
        cell_data=[{n: [v[k][:nq], v[k][nq:]] for n, v in cdata.items()}
                   for k in range(steps)])
    return pvd, verts, pdata, cdata


def _is_static(values: np.ndarray) -> bool:
    return bool(all(np.array_equal(values[k], values[0]) for k in range(len(values))))


def test_arrays_dtypes_static_and_cells(tmp_path: Path) -> None:
    pvd, verts, pdata, cdata = _typed_series(tmp_path)
    s = _read(pvd)
    assert s.verts.dtype == np.float64 and s.verts.tobytes() == verts.tobytes()
    assert np.array_equal(s.times, [0, 0.5, 1.0, 1.5])
    assert s.cells.types is not None
    assert s.cells.types.tolist() == [9] * 9 + [5] * 2
    assert np.array_equal(s.cells.offsets, np.arange(0, 4 * 9 + 1, 4).tolist() + [39, 42])
    assert s.cells.connectivity[-6:].tolist() == [0, 5, 4, 5, 10, 9]
    for got, want in ((s.point_data, pdata), (s.cell_data, cdata)):
        assert list(got) == list(want)
        for name, values in want.items():
            g = got[name]
            if _is_static(values):
                assert isinstance(g, pystm.Static), name
                v = np.asarray(g.values)
                assert v.dtype == values.dtype and v.shape == values.shape[1:], name
                assert v.tobytes() == values[0].tobytes(), name
            else:
                assert isinstance(g, np.ndarray), name
                assert g.dtype == values.dtype and g.tobytes() == values.tobytes(), name
            assert s.array(name, "point" if got is s.point_data else "cell").tobytes() == \
                values.tobytes()
    statics = [n for n, v in {**s.point_data, **s.cell_data}.items()
               if isinstance(v, pystm.Static)]
    assert len(statics) == 4 + 3
    # static=False: every array [F, N(, C)].
    s2 = _read(pvd, static=False)
    for got, want in ((s2.point_data, pdata), (s2.cell_data, cdata)):
        for name, values in want.items():
            assert isinstance(got[name], np.ndarray)
            assert got[name].tobytes() == values.tobytes()  # type: ignore[union-attr]


def test_series_encode_round_trip_and_helper(tmp_path: Path) -> None:
    pvd, verts, pdata, cdata = _typed_series(tmp_path)
    s = _read(pvd)
    out = tmp_path / "typed.stm"
    pystm.encode_file(out, s.verts, s.cells, s.times, point_data=s.point_data,
                      cell_data=s.cell_data, max_error=1e-5)
    with pystm.open(out) as r:
        assert np.array_equal(r.times, s.times)
        assert np.abs(r[:] - verts).max() <= 1e-5
        for got, want in ((r.point_data, pdata), (r.cell_data, cdata)):
            assert list(got) == list(want)
            for name, values in want.items():
                a = got[name]
                assert a.static == _is_static(values), name
                back = a[:]
                assert back.dtype == values.dtype and back.tobytes() == values.tobytes(), name
        for frame in (0, 3):
            _check_vtk(r.to_vtk(frame) if _has_vtk() else _no_vtk(), r[frame], r.cells,
                       _arrays_at(r, frame, "point"), _arrays_at(r, frame, "cell"))
    # The helpers give the same stream as the explicit calls.
    helper = tmp_path / "helper.stm"
    s.encode_file(helper, max_error=1e-5)
    assert helper.read_bytes() == out.read_bytes()
    assert bytes(s.encode(max_error=1e-5)) == out.read_bytes()


def _has_vtk() -> bool:
    try:
        import vtkmodules.vtkCommonDataModel  # noqa: F401
    except ImportError:
        return False
    return True


def _no_vtk() -> Any:
    pytest.skip("the hand-off to VTK needs vtk (pip install vtk)")


def test_pyvista_hand_off_of_every_dtype(tmp_path: Path) -> None:
    pv = pytest.importorskip("pyvista", reason="the hand-off to PyVista needs pyvista")
    pvd, verts, pdata, cdata = _typed_series(tmp_path)
    s = _read(pvd)
    r = pystm.open(s.encode(max_error=1e-5))
    for frame in (1, -1):
        g = r.to_pyvista(frame)
        assert isinstance(g, pv.UnstructuredGrid)
        assert g.points.dtype == np.float64 and np.array_equal(g.points, r[frame])
        assert np.array_equal(g.celltypes, s.cells.types)
        for got, want in ((g.point_data, pdata), (g.cell_data, cdata)):
            assert sorted(got.keys()) == sorted(want)
            for name, values in want.items():
                v = np.asarray(got[name])
                assert v.dtype == values.dtype and v.tobytes() == values[frame].tobytes(), name
    sg = s.to_pyvista(2)
    assert np.array_equal(sg.points, verts[2])
    assert np.array_equal(sg.point_data["p_int8"], pdata["p_int8"][2])
    with pytest.raises(IndexError):
        r.to_pyvista(4)
    with pytest.raises(IndexError):
        s.to_pyvista(-5)


def test_vtk_cell_types_and_wedge_order(tmp_path: Path) -> None:
    """Every cell type libstm stores, written by hand in VTK's layout (meshio keeps
    wedges in gmsh's order: read_pvd must give VTK's back)."""
    pts = np.random.default_rng(1).uniform(-1, 1, (12, 3))
    cells = [(0,), (0, 1), (0, 1, 2), (0, 1, 2, 3, 4), (0, 1, 2, 3), (0, 1, 2, 3),
             tuple(range(8)), (0, 1, 2, 3, 4, 5), (0, 1, 2, 3, 4), (4, 5, 6, 7),
             (1, 2, 3, 4, 5, 6), (0, 1, 2, 3, 4, 5, 6)]
    types = [1, 3, 5, 7, 9, 10, 12, 13, 14, 9, 13, 7]
    files = []
    for k in range(3):
        _ascii_vtu(tmp_path / f"c{k}.vtu", pts * (1 + 0.1 * k), types, cells,
                   point_arrays=[_data_array("w", np.arange(12, dtype=np.int16) * k)],
                   cell_arrays=[_data_array("id", np.arange(12, dtype=np.uint16))])
        files.append(f"c{k}.vtu")
    s = _read(_pvd(tmp_path, files, [0.0, 1.0, 2.0]))
    want_types = types
    assert s.cells.types is not None and s.cells.types.tolist() == want_types
    want_cells = [list(c) for c in cells]
    got = [s.cells.connectivity[s.cells.offsets[c]:s.cells.offsets[c + 1]].tolist()
           for c in range(len(cells))]
    assert got == want_cells
    assert isinstance(s.cell_data["id"], pystm.Static)
    assert np.array_equal(s.cell_data["id"].values, np.arange(12))
    assert np.asarray(s.cell_data["id"].values).dtype == np.uint16
    assert s.point_data["w"].dtype == np.int16  # type: ignore[union-attr]
    r = pystm.open(s.encode(max_error=1e-5))
    assert r.cells.types.tolist() == want_types
    assert np.array_equal(r.cells.connectivity, s.cells.connectivity)
    if _has_vtk():
        # VTK itself reads the cells back with the points in the order written.
        g = r.to_vtk(1)
        for c in range(len(cells)):
            ids = g.GetCell(c).GetPointIds()
            assert [ids.GetId(i) for i in range(ids.GetNumberOfIds())] == want_cells[c]
            assert g.GetCellType(c) == want_types[c]


def test_float32_points_and_steps_sorted(tmp_path: Path) -> None:
    pts, quads = _grid(3)
    verts = _moving(pts, 3, np.float32)
    pvd = _meshio_series(tmp_path, verts, [("quad", quads)], [0.0, 1.0, 2.0])
    # The same steps listed out of order: taken in timestep order.
    shuffled = _pvd(tmp_path, ["step_002.vtu", "step_000.vtu", "step_001.vtu"],
                    [2.0, 0.0, 1.0], name="shuffled.pvd")
    for p in (pvd, shuffled):
        s = _read(p)
        assert s.verts.dtype == np.float32 and s.verts.tobytes() == verts.tobytes()
        assert np.array_equal(s.times, [0.0, 1.0, 2.0])
        assert s.point_data == {} and s.cell_data == {}
    # Without timesteps: the listed order, times 0, 1, 2.
    s = _read(_pvd(tmp_path, ["step_001.vtu", "step_000.vtu"], name="plain.pvd"))
    assert np.array_equal(s.times, [0.0, 1.0])
    assert np.array_equal(s.verts[0], verts[1])
    r = pystm.open(s.encode())
    assert r.dtype == np.float32


# -- refusals ------------------------------------------------------------------------

def _quad_series(tmp_path: Path, point_data: list[dict[str, Any]],
                 cell_data: Optional[list[dict[str, Any]]] = None,
                 cells: Optional[list[list[tuple[str, np.ndarray]]]] = None,
                 points: Optional[list[np.ndarray]] = None) -> Path:
    pts, quads = _grid(3)
    files = []
    for k in range(len(point_data)):
        m = meshio.Mesh(points[k] if points else pts + [0, 0, 0.1 * k],
                        cells[k] if cells else [("quad", quads)],
                        point_data=point_data[k],
                        cell_data=cell_data[k] if cell_data else None)
        meshio.write(tmp_path / f"q{k}.vtu", m, file_format="vtu")
        files.append(f"q{k}.vtu")
    return _pvd(tmp_path, files, [float(k) for k in range(len(point_data))])


def test_array_missing_from_a_step(tmp_path: Path) -> None:
    a = np.arange(9, dtype=np.float64)
    pvd = _quad_series(tmp_path, [{"T": a, "ok": a}, {"ok": a}, {"T": a + 1, "ok": a}])
    with pytest.raises(ValueError, match=r"point array 'T' \(Float64\) missing from time "
                                         r"step 1 \(present in 2 of 3\).*drop=\('T',\)"):
        _read(pvd)
    s = _read(pvd, drop=["T"])
    assert list(s.point_data) == ["ok"] and s.dropped == (("point", "T"),)
    assert isinstance(s.point_data["ok"], pystm.Static)


def test_components_and_dtype_changing(tmp_path: Path) -> None:
    a = np.arange(9, dtype=np.float64)
    pvd = _quad_series(tmp_path, [{"V": np.stack([a, a], 1), "D": a},
                                  {"V": np.stack([a, a, a], 1), "D": a.astype(np.float32)}])
    with pytest.raises(ValueError) as e:
        _read(pvd)
    msg = str(e.value)
    assert "'V'" in msg and "2 components at time step 0 and 3 at time step 1" in msg
    assert "'D'" in msg and "float64 at time step 0 and float32 at time step 1" in msg
    assert "drop=('D', 'V')" in msg or "drop=('V', 'D')" in msg
    assert _read(pvd, drop="*").point_data == {}


def test_mesh_changing(tmp_path: Path) -> None:
    pts, quads = _grid(3)
    other = quads.copy()
    other[0] = other[0][::-1]
    a = np.zeros(9)
    pvd = _quad_series(tmp_path, [{"a": a}] * 3,
                       cells=[[("quad", quads)], [("quad", quads)], [("quad", other)]])
    with pytest.raises(ValueError, match=r"step 2 \(q2\.vtu, t = 2\): the cells differ"):
        _read(pvd)
    fewer = [pts, pts[:8], pts]
    pvd = _quad_series(tmp_path, [{}, {}, {}], points=fewer,
                       cells=[[("quad", quads)], [("quad", quads[:2])], [("quad", quads)]])
    with pytest.raises(ValueError, match="step 1 .* has 8 points where step 0 has 9"):
        _read(pvd)


def test_strings_and_bits_refused_unless_dropped(tmp_path: Path) -> None:
    pts, quads = _grid(3)
    files = []
    for k in range(2):
        _ascii_vtu(tmp_path / f"s{k}.vtu", pts + [0, 0, k], [9] * 4, quads.tolist(),
                   point_arrays=[_data_array("T", np.arange(9.0) * k),
                                 _data_array("label", "97 0 98 0", "String", 1)],
                   cell_arrays=[_data_array("flag", "1 0 1 1", "Bit", 1)],
                   field_arrays=[_data_array("TimeValue", np.array([float(k)])),
                                 _data_array("note", "120 0", "String", 1)])
        files.append(f"s{k}.vtu")
    pvd = _pvd(tmp_path, files, [0.0, 1.0])
    with pytest.warns(UserWarning, match="field data 'note' is not read"), \
            pytest.raises(ValueError) as e:
        pystm.read_pvd(pvd)
    msg = str(e.value)
    assert "point array 'label' (String) of the VTK type String" in msg
    assert "cell array 'flag' (Bit) of the VTK type Bit" in msg
    # Dropped, the rest is read (meshio reads a copy without them); TimeValue equal
    # to the timesteps is the times themselves, not warned about.
    s = _read(pvd, drop=("label", "flag", "note"))
    assert list(s.point_data) == ["T"] and s.cell_data == {}
    assert np.array_equal(s.point_data["T"], [np.zeros(9), np.arange(9.0)])
    assert set(s.dropped) == {("point", "label"), ("cell", "flag"), ("field", "note")}
    assert not list(tmp_path.glob("pystm-pvd-*"))


def test_cells_libstm_does_not_store(tmp_path: Path) -> None:
    pts = np.random.default_rng(2).uniform(size=(6, 3))
    # A Lagrange triangle of order 2 (the 6-point quadratic triangle, triangle6, is
    # stored: test_quadratic.py).
    m = meshio.Mesh(pts, [("VTK_LAGRANGE_TRIANGLE", np.arange(6)[None])])
    meshio.write(tmp_path / "t6.vtu", m, file_format="vtu")
    with pytest.raises(ValueError, match="meshio type 'VTK_LAGRANGE_TRIANGLE', which libstm "
                                         "does not store; libstm stores linear cells and "
                                         "the fixed-size quadratic ones"):
        _read(_pvd(tmp_path, ["t6.vtu"], [0.0]))
    # A pixel, which meshio fails on.
    _ascii_vtu(tmp_path / "px.vtu", pts[:4], [8], [(0, 1, 2, 3)])
    with pytest.raises(ValueError, match=r"px.vtu, t = 0\): meshio cannot read it "
                                         r"\(KeyError: 'pixel'\)"):
        _read(_pvd(tmp_path, ["px.vtu"], [0.0]))
    # Cells meshio skips (a voxel, a poly-line): refused, not lost.
    for t, cell in ((11, tuple(range(8))), (4, (0, 1, 2))):
        pts8 = np.random.default_rng(t).uniform(size=(8, 3))
        _ascii_vtu(tmp_path / f"v{t}.vtu", pts8, [5, t], [(0, 1, 2), cell])
        with pytest.raises(ValueError, match="meshio read 1 of the file's 2 cells"), \
                warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pystm.read_pvd(_pvd(tmp_path, [f"v{t}.vtu"], [0.0]))


def test_partitioned_and_multi_piece_refused(tmp_path: Path) -> None:
    pts, quads = _grid(3)
    _ascii_vtu(tmp_path / "a.vtu", pts, [9] * 4, quads.tolist())
    _ascii_vtu(tmp_path / "b.vtu", pts, [9] * 4, quads.tolist())
    pvd = _pvd(tmp_path, ["a.vtu", "b.vtu", "a.vtu", "b.vtu"], [0.0, 0.0, 1.0, 1.0],
               parts=[0, 1, 0, 1])
    with pytest.raises(ValueError, match="timestep 0 has several data sets \\(parts '0' "
                                         "and '1'.*not a partitioned series"):
        _read(pvd)
    _ascii_vtu(tmp_path / "two.vtu", pts, [9] * 4, quads.tolist(), pieces=2)
    with pytest.raises(ValueError, match="holds 2 pieces"):
        _read(_pvd(tmp_path, ["two.vtu"], [0.0]))


def test_bad_inputs(tmp_path: Path) -> None:
    pts, quads = _grid(3)
    _ascii_vtu(tmp_path / "a.vtu", pts, [9] * 4, quads.tolist(),
               point_arrays=[_data_array("T", np.arange(9.0))])
    with pytest.raises(ValueError, match=r"drop names 'nope', which no step has"):
        _read(_pvd(tmp_path, ["a.vtu"], [0.0]), drop=("T", "nope"))
    with pytest.raises(ValueError, match="not a .vtu file"):
        _read(_pvd(tmp_path, ["a.vtp"], [0.0]))
    with pytest.raises(FileNotFoundError):
        _read(_pvd(tmp_path, ["missing.vtu"], [0.0]))
    (tmp_path / "x.pvd").write_text("<VTKFile type='UnstructuredGrid'/>")
    with pytest.raises(ValueError, match="not a .pvd collection"):
        _read(tmp_path / "x.pvd")
    with pytest.raises(ValueError, match="timestep 'soon', not a number"):
        (tmp_path / "y.pvd").write_text("<VTKFile type='Collection'><Collection><DataSet "
                                        "timestep='soon' file='a.vtu'/></Collection>"
                                        "</VTKFile>")
        _read(tmp_path / "y.pvd")
    with pytest.raises(ValueError, match=r"is too many components|has 10 components"):
        _ascii_vtu(tmp_path / "c.vtu", pts, [9] * 4, quads.tolist(),
                   point_arrays=[_data_array("big", np.zeros((9, 10)))])
        _read(_pvd(tmp_path, ["c.vtu"], [0.0]))


# -- missing packages ----------------------------------------------------------------

def test_import_errors_say_what_to_install(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    pts, quads = _grid(3)
    _ascii_vtu(tmp_path / "a.vtu", pts, [9] * 4, quads.tolist())
    pvd = _pvd(tmp_path, ["a.vtu"], [0.0])
    s = _read(pvd)
    r = pystm.open(s.encode())
    monkeypatch.setitem(sys.modules, "meshio", None)
    with pytest.raises(ImportError, match="pip install meshio"):
        pystm.read_pvd(pvd)
    monkeypatch.setitem(sys.modules, "pyvista", None)
    with pytest.raises(ImportError, match="pip install pyvista"):
        r.to_pyvista(0)
    with pytest.raises(ImportError, match="pip install pyvista"):
        s.to_pyvista(0)
    monkeypatch.setitem(sys.modules, "vtkmodules.vtkCommonCore", None)
    with pytest.raises(ImportError, match="pip install vtk"):
        r.to_vtk(0)
    with pytest.raises(ImportError, match="pip install vtk"):
        s.to_vtk(0)
