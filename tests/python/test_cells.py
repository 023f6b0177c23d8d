"""How cells are read (issue 19 row 12): a tuple of three triangles is three
triangles, never a VTK (types, offsets, connectivity) triple; what fits neither
reading is refused with a message naming both; every empty spelling is a point cloud."""

from __future__ import annotations

import numpy as np
import pytest

import pystm
from pystm._arrays import as_cells


def _same(a: pystm.Cells, b: pystm.Cells) -> bool:
    return ((a.types is None) == (b.types is None)
            and (a.types is None or np.array_equal(a.types, b.types))
            and np.array_equal(a.offsets, b.offsets)
            and np.array_equal(a.connectivity, b.connectivity))


TRIS = np.array([[0, 1, 2], [1, 2, 3], [2, 3, 0]])


@pytest.mark.parametrize("spelling", [
    ((0, 1, 2), (1, 2, 3), (2, 3, 0)),            # the tuple of three triangles
    [(0, 1, 2), (1, 2, 3), (2, 3, 0)],
    [[0, 1, 2], [1, 2, 3], [2, 3, 0]],
    tuple(np.array(TRIS, dtype=np.uint8)),        # three 1-D uint8 arrays of 3 ids
    (np.array([0, 1, 2]), np.array([1, 2, 3]), np.array([2, 3, 0])),
    TRIS, TRIS.astype(np.uint32),
], ids=["tuple", "list-of-tuples", "list", "uint8-rows", "array-rows", "array", "uint32"])
def test_three_triangles_are_triangles(spelling: object) -> None:
    cells = as_cells(spelling, 4)
    assert cells.types is None
    np.testing.assert_array_equal(cells.offsets, [0, 3, 6, 9])
    np.testing.assert_array_equal(cells.connectivity, TRIS.reshape(-1))


def test_three_triangles_encode_as_triangles() -> None:
    verts = np.random.default_rng(1).random((4, 4, 3))
    want = pystm.encode(verts, TRIS, mode=0)
    assert pystm.encode(verts, ((0, 1, 2), (1, 2, 3), (2, 3, 0)), mode=0) == want
    np.testing.assert_array_equal(pystm.open(want).faces, TRIS)


def test_rows_of_a_solid_cell_count_warn_and_stay_polygons() -> None:
    # [C, 8] is how meshio hands out hexahedra: the rule (k-point polygons) stands, but
    # the user is told, with the triple that would make them hexahedra.
    rows = np.arange(16, dtype=np.uint32).reshape(2, 8)
    with pytest.warns(UserWarning, match=r"2 rows of 8 point ids .* hexahedra.*full\(2, 12"):
        cells = as_cells(rows, 16)
    assert cells.types is None
    np.testing.assert_array_equal(cells.offsets, [0, 8, 16])
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        as_cells(np.arange(8).reshape(2, 4), 8)  # quads: no warning
        as_cells(pystm.Cells(np.full(2, 12, np.uint8), np.arange(0, 17, 8), rows.ravel()), 16)


def test_three_equal_rows_of_quads_are_quads() -> None:
    cells = as_cells(((0, 1, 2, 3), (1, 2, 3, 4), (2, 3, 4, 0)), 5)
    np.testing.assert_array_equal(cells.offsets, [0, 4, 8, 12])


@pytest.mark.parametrize("triple", [
    (None, [0, 3], [0, 1, 2]),
    ([5], [0, 3], [0, 1, 2]),
    (np.array([5, 9], np.uint8), np.array([0, 3, 7]), np.array([0, 1, 2, 0, 1, 2, 3])),
    ((5, 5), (0, 3, 6), (0, 1, 2, 1, 2, 3)),      # tuples of tuples: still a triple
    (None, np.array([0]), np.array([], np.uint32)),
])
def test_vtk_triples(triple: tuple[object, object, object]) -> None:
    cells = as_cells(triple, 4)
    assert _same(cells, pystm.Cells(
        None if triple[0] is None else np.asarray(triple[0], np.uint8),
        np.asarray(triple[1], np.uint32), np.asarray(triple[2], np.uint32)))


def test_cells_named_tuple_is_always_a_triple() -> None:
    c = pystm.Cells(None, np.array([0, 3, 6], np.uint32), np.array([0, 1, 2, 1, 2, 3], np.uint32))
    assert _same(as_cells(c, 4), c)
    # The Cells type is a triple even where a plain tuple would not be one.
    with pytest.raises(pystm.InvalidArgumentError, match="one entry per cell"):
        as_cells(pystm.Cells(np.array([5, 5, 5], np.uint8), c.offsets, c.connectivity))


@pytest.mark.parametrize("ambiguous", [
    (TRIS, TRIS, TRIS),                            # three [T, 3] arrays
    (TRIS[:2], TRIS, TRIS[:1]),
    ((0, 1, 2, 3), (1, 2, 3), (2, 3, 0)),          # rows of different lengths
    (None, TRIS, TRIS),
])
def test_tuples_fitting_neither_reading_are_refused(ambiguous: object) -> None:
    with pytest.raises(pystm.InvalidArgumentError, match="neither") as info:
        as_cells(ambiguous)
    assert "pystm.Cells" in str(info.value)


def test_ragged_rows_are_refused() -> None:
    with pytest.raises(pystm.InvalidArgumentError, match="different lengths"):
        as_cells([[0, 1, 2], [0, 1, 2, 3]])


@pytest.mark.parametrize("empty", [None, [], (), np.zeros((0, 3)), np.zeros((0, 3), np.uint32),
                                   np.zeros(0, np.int64), np.zeros((0, 4), np.int32),
                                   (None, [0], [])],
                         ids=repr)
def test_every_empty_spelling_is_a_point_cloud(empty: object) -> None:
    # cells=[] was refused while np.zeros((0, 3)) was accepted: both mean no cells.
    assert _same(as_cells(empty, 4),
                 pystm.Cells(None, np.zeros(1, np.uint32), np.zeros(0, np.uint32)))
    verts = np.random.default_rng(2).random((3, 4, 3))
    data = pystm.encode(verts, empty, mode=0)
    assert data == pystm.encode(verts, None, mode=0)
    assert pystm.open(data).faces.shape == (0, 3)


def test_rows_without_points_are_refused() -> None:
    for bad in ([[]], np.zeros((2, 0), np.int64), [[0, 1]]):
        with pytest.raises(pystm.InvalidArgumentError, match="shape"):
            as_cells(bad)


def test_empty_cells_everywhere(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # The same rule in every function taking cells.
    verts = np.random.default_rng(3).random((2, 4, 3)).astype(np.float32)
    path = tmp_path / "p.obj"
    pystm.formats.write_obj(path, verts[0], [])
    pos, cells = pystm.formats.read_obj_cells(path)
    assert pos.shape == (4, 3) and len(cells.offsets) == 1
