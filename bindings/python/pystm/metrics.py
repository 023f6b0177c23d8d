"""Error and rate metrics of libstm (docs/metrics.md; the paper's Section 5.1).

Each function takes the original and decoded animations as [F, V, 3] arrays (or one
[V, 3] frame), converts them once to float32 and calls the C implementation with the
GIL released; computation is in double.  NaN/Inf coordinates or mismatched shapes
raise InvalidArgumentError.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from . import _core
from ._arrays import CellsLike, as_cells, as_frames
from ._errors import InvalidArgumentError

__all__ = ["kg_error", "sted", "sted_components", "StedComponents", "max_error",
           "bbox_diagonal", "bpvf"]


def _pair(original: npt.ArrayLike, decoded: npt.ArrayLike
          ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    a = as_frames(original, "original", allow_single=True)
    b = as_frames(decoded, "decoded", allow_single=True)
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


def bbox_diagonal(original: npt.ArrayLike) -> float:
    """Diagonal of the bounding box of the whole animation (the scale that
    :func:`max_error` is usually divided by)."""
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


def bpvf(num_bytes: int, num_vertices: int, num_frames: int) -> float:
    """Bits per vertex per frame: 8 * bytes / (V * F); 0 if V or F is 0."""
    if num_bytes < 0 or num_vertices < 0 or num_frames < 0:
        raise InvalidArgumentError("bpvf: counts must not be negative")
    return float(_core.bpvf(int(num_bytes), int(num_vertices), int(num_frames)))
