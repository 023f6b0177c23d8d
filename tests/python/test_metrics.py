"""pystm.metrics calls the C metrics; checked against their definitions."""

from __future__ import annotations

import numpy as np
import pytest

import pystm
from pystm import metrics


def test_kg_error_definition(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    rng = np.random.default_rng(0)
    noisy = verts + rng.normal(0, 1e-3, verts.shape)
    a = verts.astype(np.float32).astype(np.float64)
    b = noisy.astype(np.float32).astype(np.float64)
    centred = a - a.mean(axis=1, keepdims=True)
    expected = 100 * np.linalg.norm(a - b) / np.linalg.norm(centred)
    assert metrics.kg_error(verts, noisy) == pytest.approx(expected, rel=1e-6)
    assert metrics.kg_error(verts, verts) == 0.0
    assert metrics.kg_error(verts[0], noisy[0]) > 0  # one [V, 3] frame


def test_max_error_and_diagonal(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    other = verts.copy()
    other[4, 5, 2] += 0.25
    assert metrics.max_error(verts, other) == pytest.approx(0.25, rel=1e-6)
    lo = verts.reshape(-1, 3).min(axis=0)
    hi = verts.reshape(-1, 3).max(axis=0)
    assert metrics.bbox_diagonal(verts) == pytest.approx(np.linalg.norm(hi - lo), rel=1e-6)


def test_sted(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    assert metrics.sted(verts, verts, faces) == 0.0
    rng = np.random.default_rng(1)
    noisy = verts + rng.normal(0, 1e-3, verts.shape)
    parts = metrics.sted_components(verts, noisy, faces)
    assert parts.sted > 0 and parts.spatial > 0 and parts.temporal >= 0
    assert metrics.sted(verts, noisy, faces) == parts.sted
    n = len(faces)
    vtk = (np.full(n, 5, np.uint8), np.arange(0, 3 * n + 1, 3), faces.reshape(-1))
    assert metrics.sted(verts, noisy, vtk) == parts.sted


def test_bpvf() -> None:
    assert metrics.bpvf(1000, 100, 10) == pytest.approx(8.0)
    assert metrics.bpvf(1000, 0, 10) == 0.0


def test_metric_argument_errors(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    with pytest.raises(pystm.InvalidArgumentError, match="differ"):
        metrics.kg_error(verts, verts[:-1])
    with pytest.raises(pystm.InvalidArgumentError):
        metrics.kg_error(np.zeros((3, 5, 3)), np.zeros((3, 5, 3)))  # zero denominator (C)
    with pytest.raises(pystm.InvalidArgumentError):
        metrics.sted(verts, verts, np.array([[0, 1, 10_000]]))


def _vertex_normals(frames: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (docs/metrics.md) in numpy, float64."""
    p = frames[:, faces]  # [F, T, 3 corners, 3]
    n = np.cross(p[:, :, 1] - p[:, :, 0], p[:, :, 2] - p[:, :, 0])
    out = np.zeros(frames.shape)
    for k in range(3):
        np.add.at(out, (slice(None), faces[:, k]), n)
    return out


def test_normal_error(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    same = metrics.normal_error(verts, verts, faces)
    assert isinstance(same, metrics.NormalError)
    assert (same.mean, same.p95, same.max) == (0.0, 0.0, 0.0)
    assert same.counted == verts.shape[0] * verts.shape[1]
    assert same.degenerate == 0 and same.faceless == 0

    rng = np.random.default_rng(2)
    noisy = verts + rng.normal(0, 2e-3, verts.shape)
    e = metrics.normal_error(verts, noisy, faces)
    # The same definition in numpy on the float32 coordinates the C code reads.
    a = _vertex_normals(verts.astype(np.float32).astype(np.float64), faces)
    b = _vertex_normals(noisy.astype(np.float32).astype(np.float64), faces)
    cos = np.sum(a * b, axis=-1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    angles = np.sort(np.degrees(np.arccos(np.clip(cos, -1, 1))).ravel())
    rank = int(np.ceil(0.95 * angles.size))  # nearest rank
    assert e.mean == pytest.approx(angles.mean(), rel=1e-6)
    assert e.max == pytest.approx(angles[-1], rel=1e-6)
    assert angles[rank - 1] - 1e-6 <= e.p95 < angles[rank - 1] + 1e-3
    assert e.mean > 0.1

    # A rigid turn about the z axis moves every normal by its angle to the axis'
    # perpendicular; about an axis in the sheet's plane (y here, the sheet nearly flat
    # along y) each normal turns by about the angle.  Checked loosely; the C tests
    # hold the closed forms.
    t = np.radians(20)
    rot = np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])
    turned = metrics.normal_error(verts, verts @ rot.T, faces)
    assert 15 < turned.mean <= 20 + 1e-3 and turned.max == pytest.approx(20, abs=1e-3)

    # One [V, 3] frame, float64 far from the origin (shifted first), a VTK triple.
    far = verts + 1e7
    assert metrics.normal_error(far, far + (noisy - verts), faces).mean == pytest.approx(
        e.mean, rel=1e-3)
    assert metrics.normal_error(verts[0], noisy[0], faces).counted == verts.shape[1]
    n = len(faces)
    vtk = (np.full(n, 5, np.uint8), np.arange(0, 3 * n + 1, 3), faces.reshape(-1))
    assert metrics.normal_error(verts, noisy, vtk) == e

    # No face: NaN angles, every vertex faceless.
    lines = (np.full(1, 3, np.uint8), np.array([0, 2]), np.array([0, 1]))
    none = metrics.normal_error(verts, noisy, lines)
    assert np.isnan(none.mean) and np.isnan(none.p95) and np.isnan(none.max)
    assert none.counted == 0 and none.faceless == verts.shape[1]

    with pytest.raises(pystm.InvalidArgumentError):
        metrics.normal_error(verts, verts, np.array([[0, 1, 10_000]]))
    with pytest.raises(pystm.InvalidArgumentError, match="differ"):
        metrics.normal_error(verts, verts[:-1], faces)
