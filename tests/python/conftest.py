"""Shared fixtures of the pystm tests: the real animations of ../shared/data (relative
to the repository root), cut to a few frames to keep the run short; tests that need
them skip cleanly when the folder is absent."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
import pytest

import pystm

REPO_ROOT = Path(__file__).resolve().parents[2]
DATA_DIR = Path(os.environ.get("STM_SHARED_DATA_DIR", REPO_ROOT.parent / "shared" / "data"))


def data_paths(name: str) -> tuple[Path, Path]:
    """(NAME.obj, NAME.pc2) of a shared data set, or skip the test."""
    obj = DATA_DIR / name / f"{name}.obj"
    pc2 = DATA_DIR / name / f"{name}.pc2"
    if not (obj.is_file() and pc2.is_file()):
        pytest.skip(f"shared data set {name} not found under {DATA_DIR}")
    return obj, pc2


@functools.lru_cache(maxsize=None)
def _load(name: str) -> pystm.formats.Animation:
    obj, pc2 = data_paths(name)
    return pystm.formats.load(obj, pc2)


def load_cut(name: str, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """The first `frames` frames of a data set and its triangles."""
    anim = _load(name)
    return anim.verts[:frames], anim.faces


@pytest.fixture(scope="session")
def bone() -> tuple[np.ndarray, np.ndarray]:
    """bone: 754 vertices; 60 of its 400 frames."""
    return load_cut("bone", 60)


@pytest.fixture(scope="session")
def bone_stream(bone: tuple[np.ndarray, np.ndarray]) -> bytes:
    """bone (60 frames) encoded with the paper's codec (1), mode 0, blocks of 16 frames
    (4 segments)."""
    verts, faces = bone
    return pystm.encode(verts, faces, mode=0, block_frames=16, codec=1, omega=0.999)


@pytest.fixture()
def sheet() -> tuple[np.ndarray, np.ndarray]:
    """A small generated waving sheet (no shared data needed): 12 frames of an
    8 x 8 grid, and its triangles."""
    n = 8
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    frames = []
    for f in range(12):
        z = 0.1 * np.sin(2 * np.pi * (x + 0.05 * f)) * y
        frames.append(np.stack([x, y, z], axis=-1).reshape(-1, 3))
    verts = np.asarray(frames, dtype=np.float64)
    tris = []
    for i in range(n - 1):
        for j in range(n - 1):
            a = i * n + j
            tris += [(a, a + 1, a + n), (a + 1, a + n + 1, a + n)]
    return verts, np.asarray(tris, dtype=np.int64)
