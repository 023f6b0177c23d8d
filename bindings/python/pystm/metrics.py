"""Error and rate metrics of libstm (docs/metrics.md; the paper's Section 5.1).

Each function takes the original and decoded animations as [F, V, 3] arrays (or one
[V, 3] frame), converts them once to float32 and calls the C implementation with the
GIL released; computation is in double.  NaN/Inf coordinates or mismatched shapes
raise InvalidArgumentError.

float64 inputs keep their precision far from the origin: when any array of a call is
float64 (or wider), every array of that call is first shifted in double by one common
origin, the midpoint of the bounding box of the original's first frame, and only the
shifted coordinates are converted to float32.  Every metric here is invariant under
a common translation, so the result is the same figure, computed from coordinates
relative to the body instead of rounded at its distance from the origin.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np
import numpy.typing as npt

from . import _core
from ._arrays import (CellsLike, as_cells, as_frames, as_frames_keep, common_origin,
                      keeps_float64)
from ._errors import InvalidArgumentError

__all__ = ["kg_error", "sted", "sted_components", "StedComponents", "normal_error",
           "NormalError", "max_error", "motion_error", "bbox_diagonal", "bpvf"]


def _shifted(arrays: list[tuple[npt.ArrayLike, str]]) -> list[npt.NDArray[np.float32]]:
    """The arrays as float32 [n, V, 3]; when any is float64, all shifted first (in
    double) by the common origin of the first one's first frame."""
    if not any(keeps_float64(a) for a, _ in arrays):
        return [as_frames(a, name, allow_single=True) for a, name in arrays]
    wide = [as_frames_keep(a, name, allow_single=True) for a, name in arrays]
    origin = common_origin(wide[0])
    return [as_frames(np.asarray(w, dtype=np.float64) - origin, name, allow_single=True)
            for w, (_, name) in zip(wide, arrays)]


def _pair(original: npt.ArrayLike, decoded: npt.ArrayLike
          ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    a, b = _shifted([(original, "original"), (decoded, "decoded")])
    if a.shape != b.shape:
        raise InvalidArgumentError(
            f"original {list(a.shape)} and decoded {list(b.shape)} differ in shape")
    return a, b


def kg_error(original: npt.ArrayLike, decoded: npt.ArrayLike) -> float:
    """KG error (Karni & Gotsman 2004; the paper's Eq. 11) in percent:
    100 * ||A - A'||_F / ||A - E(A)||_F, E(A) holding each frame's centroid."""
    a, b = _pair(original, decoded)
    return float(_core.kg_error(a, b))


def max_error(original: npt.ArrayLike, decoded: npt.ArrayLike) -> float:
    """Largest absolute coordinate error max |a - a'| over all coordinates."""
    a, b = _pair(original, decoded)
    return float(_core.max_error(a, b)[0])


def motion_error(original: npt.ArrayLike, decoded: npt.ArrayLike,
                 reference: Optional[npt.ArrayLike] = None,
                 decoded_reference: Optional[npt.ArrayLike] = None) -> float:
    """Motion error in percent (stm_metric_motion_error): 100 * sqrt(sum |(a_t - a_0)
    - (a'_t - a'_0)|^2 / sum |a_t - a_0|^2) over frames t and vertices, a_0 being the
    first frame of ``original`` and a'_0 that of ``decoded``, or ``reference`` and
    ``decoded_reference`` (one [V, 3] frame each, both or neither) when given: the
    first frame of the file whose later frames these are.  It says how much of the
    motion is lost, where KG (relative to the shape's spread) does not; the encoder's
    ``target_motion`` parameter bounds it (5 % by default).  InvalidArgumentError
    when nothing moves."""
    if (reference is None) != (decoded_reference is None):
        raise InvalidArgumentError(
            "motion_error: give both reference and decoded_reference, or neither")
    items = [(original, "original"), (decoded, "decoded")]
    if reference is not None and decoded_reference is not None:
        items += [(reference, "reference"), (decoded_reference, "decoded_reference")]
    arrays = _shifted(items)
    a, b = arrays[0], arrays[1]
    if a.shape != b.shape:
        raise InvalidArgumentError(
            f"original {list(a.shape)} and decoded {list(b.shape)} differ in shape")
    r: Optional[npt.NDArray[np.float32]] = None
    rb: Optional[npt.NDArray[np.float32]] = None
    if len(arrays) == 4:
        r, rb = arrays[2], arrays[3]
        for arr, name in ((r, "reference"), (rb, "decoded_reference")):
            if arr.shape != (1,) + a.shape[1:]:
                raise InvalidArgumentError(
                    f"{name} must be one frame [{a.shape[1]}, 3], got {list(arr.shape)}")
    return float(_core.motion_error(a, b, r, rb))


def bbox_diagonal(original: npt.ArrayLike) -> float:
    """Diagonal of the bounding box of the whole animation (the scale that
    :func:`max_error` is usually divided by); float64 input in double."""
    if keeps_float64(original):
        pts = as_frames_keep(original, "original", allow_single=True).reshape(-1, 3)
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    a = as_frames(original, "original", allow_single=True)
    return float(_core.bbox_diagonal(a))


class StedComponents(NamedTuple):
    """STED and its spatial and temporal parts, as fractions."""

    sted: float
    spatial: float
    temporal: float


def sted_components(original: npt.ArrayLike, decoded: npt.ArrayLike,
                    cells: CellsLike) -> StedComponents:
    """STED (Vasa & Skala 2011) with the defaults of the authors' tool, and its
    spatial and temporal parts (fractions).  Edges come from ``cells`` (a [T, 3]
    array or a (types, offsets, connectivity) triple)."""
    a, b = _pair(original, decoded)
    c = as_cells(cells, a.shape[1])
    s, ss, st = _core.sted(a, b, c.types, c.offsets, c.connectivity)
    return StedComponents(float(s), float(ss), float(st))


def sted(original: npt.ArrayLike, decoded: npt.ArrayLike, cells: CellsLike) -> float:
    """STED (Vasa & Skala 2011) as a fraction; see :func:`sted_components`."""
    return sted_components(original, decoded, cells).sted


class NormalError(NamedTuple):
    """The angle between original and decoded vertex normals, in degrees, over every
    vertex on a face and every frame (docs/metrics.md), and what was left out."""

    mean: float
    """Mean angle; NaN when nothing was measured."""
    p95: float
    """95th percentile, nearest rank, to 0.001 degree (a measured angle, never below
    the exact value); NaN when nothing was measured."""
    max: float
    """Largest angle; NaN when nothing was measured."""
    counted: int
    """Vertex-frame pairs measured."""
    degenerate: int
    """Vertex-frame pairs left out: the original or decoded normal is zero."""
    faceless: int
    """Vertices on no face (lines, vertex cells, inside a volume), left out."""


def normal_error(original: npt.ArrayLike, decoded: npt.ArrayLike,
                 cells: CellsLike) -> NormalError:
    """Vertex-normal error (stm_metric_normal_error): per frame, each face of
    ``cells`` (a [T, 3] array or a (types, offsets, connectivity) triple; 2D cells and
    the boundary faces of 3D cells) fanned from its first point, each triangle's
    normal (p1-p0) x (p2-p0) added to its vertices, and the angle between the
    original's and the decoded vertex normal measured.  Returns mean, 95th percentile
    and max in degrees with the counts of what was left out (NaN angles when no
    vertex lies on a face)."""
    a, b = _pair(original, decoded)
    c = as_cells(cells, a.shape[1])
    mean, p95, top, counted, degenerate, faceless = _core.normal_error(
        a, b, c.types, c.offsets, c.connectivity)
    return NormalError(float(mean), float(p95), float(top), int(counted), int(degenerate),
                       int(faceless))


def bpvf(num_bytes: int, num_vertices: int, num_frames: int) -> float:
    """Bits per vertex per frame: 8 * bytes / (V * F); 0 if V or F is 0."""
    if num_bytes < 0 or num_vertices < 0 or num_frames < 0:
        raise InvalidArgumentError("bpvf: counts must not be negative")
    return float(_core.bpvf(int(num_bytes), int(num_vertices), int(num_frames)))
