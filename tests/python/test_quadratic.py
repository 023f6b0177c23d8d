"""Quadratic finite-element cells (format 1.5) through pystm: meshio's names
(pystm.formats.MESHIO_CELL_TYPES and MESHIO_NAMES), a .pvd series of every quadratic
type read with read_pvd, encoded and read back with the same cells, written back with
meshio through pystm.formats.meshio_cells; the cells meshio reads are VTK's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pystm
from pystm import formats

meshio = pytest.importorskip("meshio", reason="read_pvd needs meshio (pip install meshio)")

#: meshio name: (VTK type, points).
QUADRATIC = {"line3": (21, 3), "triangle6": (22, 6), "quad8": (23, 8), "tetra10": (24, 10),
             "hexahedron20": (25, 20), "wedge15": (26, 15), "pyramid13": (27, 13),
             "quad9": (28, 9), "hexahedron27": (29, 27), "triangle7": (34, 7)}


def _pvd(folder: Path, files: list[str], times: list[float]) -> Path:
    rows = "".join(f'<DataSet timestep="{t!r}" group="" part="0" file="{f}"/>'
                   for f, t in zip(files, times))
    path = folder / "series.pvd"
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
                    'byte_order="LittleEndian"><Collection>' + rows +
                    "</Collection></VTKFile>\n")
    return path


def test_meshio_names_both_ways() -> None:
    for name, (vtk, _) in QUADRATIC.items():
        assert formats.MESHIO_CELL_TYPES[name] == vtk
        assert formats.MESHIO_NAMES[vtk] == name
        # meshio itself agrees on the VTK number.
        from meshio._vtk_common import meshio_to_vtk_type
        assert meshio_to_vtk_type[name] == vtk


def _meshio_holds(name: str) -> bool:
    """meshio 5.3.5 has no topological dimension for wedge15, pyramid13 and triangle7,
    so it can neither make nor read a mesh of them (a KeyError)."""
    from meshio._mesh import topological_dimension
    return name in topological_dimension


def test_quadratic_series_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    # Two cells of every quadratic type meshio holds (sharing no points), then two
    # linear tetrahedra: a mixed mesh, in blocks as meshio keeps them.
    blocks, n = [], 0
    for name, (_, k) in QUADRATIC.items():
        if not _meshio_holds(name):
            continue
        blocks.append((name, np.arange(n, n + 2 * k).reshape(2, k)))
        n += 2 * k
    blocks.append(("tetra", np.arange(n, n + 8).reshape(2, 4)))
    n += 8
    rest = rng.uniform(size=(n, 3))
    times = [0.0, 0.5, 1.0, 1.5]
    files = []
    for s, t in enumerate(times):
        pts = rest + 0.05 * np.sin(3 * rest[:, [1, 2, 0]] + t)
        f = f"step{s}.vtu"
        meshio.write(tmp_path / f, meshio.Mesh(pts, blocks,
                                               point_data={"T": pts[:, 0] * 10}),
                     file_format="vtu")
        files.append(f)
    series = pystm.read_pvd(_pvd(tmp_path, files, times))
    want_types = np.concatenate([np.full(len(b), formats.MESHIO_CELL_TYPES[nm], np.uint8)
                                 for nm, b in blocks])
    assert np.array_equal(series.cells.types, want_types)
    assert np.array_equal(series.cells.connectivity, np.concatenate([b.ravel() for _, b in blocks]))
    out = tmp_path / "q.stm"
    series.encode_file(out, max_error=1e-4)
    with pystm.open(out) as r:
        assert r.format_version == (1, 6)
        assert np.array_equal(r.cells.types, series.cells.types)
        assert np.array_equal(r.cells.offsets, series.cells.offsets)
        assert np.array_equal(r.cells.connectivity, series.cells.connectivity)
        for f in range(len(times)):
            assert np.abs(r[f].astype(np.float64) - series.verts[f]).max() <= 1e-4 * 1.0001
        # The point array, predicted along the quadratic cells' pieces, within its bound.
        acc = r.point_data["T"]
        got = np.asarray(acc[:], np.float64)
        want = np.asarray(series.point_data["T"], np.float64)
        assert got.shape == want.shape
        assert np.abs(got - want).max() <= max(float(acc.bound), 0.0) * 1.0001 + 1e-12
        # Back to meshio: the same blocks, written and read again by meshio.
        back = formats.meshio_cells(r.cells)
        assert [nm for nm, _ in back] == [nm for nm, _ in blocks]
        for (nm, got), (_, want) in zip(back, blocks):
            assert np.array_equal(got, want), nm
        meshio.write(tmp_path / "back.vtu", meshio.Mesh(r[0], back), file_format="vtu")
        again = meshio.read(tmp_path / "back.vtu")
        assert [c.type for c in again.cells] == [nm for nm, _ in blocks]
        for c, (_, want) in zip(again.cells, blocks):
            assert np.array_equal(c.data, want)
    # pystm's version check: quadratic cells are 1.6 (no CONN encoding 4, which codes
    # triangles only); pystm.FORMAT_VERSION is 1.8 (bounded arrays' residual model 1).
    assert pystm.FORMAT_VERSION == (1, 8)


def test_quadratic_types_meshio_lacks(tmp_path: Path) -> None:
    # The types meshio cannot hold are refused by read_pvd as meshio's failure, named
    # (not as a type libstm does not store); pystm.encode stores them all the same.
    from test_series import _ascii_vtu
    for name, (vtk, k) in QUADRATIC.items():
        pts = np.random.default_rng(vtk).uniform(size=(k, 3))
        cells = pystm.Cells(np.array([vtk], np.uint8), np.array([0, k], np.uint32),
                            np.arange(k, dtype=np.uint32))
        frames = np.stack([pts, pts + 0.01]).astype(np.float32)
        with pystm.open(pystm.encode(frames, cells, max_error=1e-4)) as r:
            assert r.format_version == (1, 6)
            assert np.array_equal(r.cells.types, [vtk])
            assert np.array_equal(r.cells.connectivity, np.arange(k))
            assert formats.meshio_cells(r.cells)[0][0] == name
        if _meshio_holds(name):
            continue
        _ascii_vtu(tmp_path / f"{name}.vtu", pts, [vtk], [list(range(k))])
        with pytest.raises(ValueError, match="meshio cannot read it"):
            pystm.read_pvd(_pvd(tmp_path, [f"{name}.vtu"], [0.0]))


def test_meshio_cells_wedge_order_and_polygons() -> None:
    # A linear wedge in VTK's order goes back to meshio's (gmsh's) order; a polygon
    # of 3 points is a triangle; a poly-line has no meshio block.
    cells = pystm.Cells(np.array([13, 7, 7, 26], np.uint8),
                        np.array([0, 6, 9, 13, 28], np.uint32),
                        np.arange(28, dtype=np.uint32))
    back = formats.meshio_cells(cells)
    assert [nm for nm, _ in back] == ["wedge", "triangle", "polygon", "wedge15"]
    assert back[0][1].tolist() == [[0, 2, 1, 3, 5, 4]]
    assert back[3][1].tolist() == [list(range(13, 28))]
    with pytest.raises(ValueError, match="VTK type 4"):
        formats.meshio_cells(pystm.Cells(np.array([4], np.uint8), np.array([0, 3], np.uint32),
                                         np.arange(3, dtype=np.uint32)))
