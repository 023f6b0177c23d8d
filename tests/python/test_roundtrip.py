"""Round trips on the shared data: the decoded animation stays within the KG error
bound that omega gives (the paper's codec 1, mode 0, one vertex group: KG <= 100 *
sqrt(1 - omega) %)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pystm
from conftest import load_cut


@pytest.mark.parametrize("name", ["bone", "robot-dance"])
@pytest.mark.parametrize("omega", [0.99, 0.9999])
def test_kg_error_within_omega_bound(name: str, omega: float) -> None:
    verts, faces = load_cut(name, 50)
    data = pystm.encode(verts, faces, mode=0, groups=1, codec=1, omega=omega)
    with pystm.open(data) as reader:
        assert len(reader) == verts.shape[0]
        assert reader.num_vertices == verts.shape[1]
        decoded = reader[:]
    assert decoded.dtype == np.float32 and decoded.shape == verts.shape
    kg = pystm.metrics.kg_error(verts, decoded)
    assert kg <= 100 * math.sqrt(1 - omega) * (1 + 1e-6)


def test_default_parameters_round_trip(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    data = pystm.encode(verts, faces)
    reader = pystm.open(data)
    decoded = reader[:]
    assert decoded.shape == verts.shape
    assert np.isfinite(decoded).all()
    assert pystm.metrics.kg_error(verts, decoded) < 100
    np.testing.assert_array_equal(reader.faces, faces)
    assert reader.params["omega"] == pystm.parameters()["omega"].default


def test_generated_sheet_round_trip(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet  # float64 and int64 in: converted once
    data = pystm.encode(verts, faces, mode=0, groups=1, codec=1, omega=0.9999)
    decoded = pystm.open(data)[:]
    assert pystm.metrics.kg_error(verts, decoded) <= 1.0 + 1e-6


def test_times_are_stored(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    times = 0.5 + np.arange(len(verts)) / 24.0
    reader = pystm.open(pystm.encode(verts, faces, times, mode=0))
    np.testing.assert_array_equal(reader.times, times)
    default = pystm.open(pystm.encode(verts, faces, mode=0))
    np.testing.assert_array_equal(default.times, np.arange(len(verts), dtype=np.float64))


def test_quad_and_vtk_cells(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    n = 8
    quads = [(i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j)
             for i in range(n - 1) for j in range(n - 1)]
    quads_arr = np.asarray(quads)
    offsets = np.arange(0, 4 * len(quads) + 1, 4)
    types = np.full(len(quads), 9, np.uint8)  # VTK_QUAD
    a = pystm.encode(verts, quads_arr, mode=0)
    b = pystm.encode(verts, (types, offsets, quads_arr.reshape(-1)), mode=0)
    reader = pystm.open(b)
    cells = reader.cells
    np.testing.assert_array_equal(cells.offsets, offsets)
    np.testing.assert_array_equal(cells.connectivity, quads_arr.reshape(-1))
    np.testing.assert_array_equal(cells.types, types)
    with pytest.raises(ValueError):
        reader.faces
    np.testing.assert_array_equal(pystm.open(a)[:], reader[:])


def test_point_cloud(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    reader = pystm.open(pystm.encode(verts, None, mode=0))
    assert len(reader.cells.offsets) == 1
    assert reader.faces.shape == (0, 3)
    assert reader[:].shape == verts.shape


def test_encode_file_equals_encode(tmp_path, bone_stream: bytes,
                                   bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    path = tmp_path / "bone.stm"
    n = pystm.encode_file(path, verts, faces, mode=0, block_frames=16, codec=1, omega=0.999)
    assert n == path.stat().st_size
    assert path.read_bytes() == bone_stream
    with pystm.open(path) as reader:
        np.testing.assert_array_equal(reader[:], pystm.open(bone_stream)[:])
    assert not list(tmp_path.glob("bone.stm*.partial"))
