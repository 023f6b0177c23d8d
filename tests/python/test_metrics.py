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
