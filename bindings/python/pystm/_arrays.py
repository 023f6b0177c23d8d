"""Argument checking shared by the encoder, metrics and formats: arrays are checked
for shape, dtype and finiteness and converted once to what the C API reads, before
any C work starts."""

from __future__ import annotations

import warnings
from typing import Any, NamedTuple, Optional, Union

import numpy as np
import numpy.typing as npt

from ._errors import InvalidArgumentError

__all__ = ["Cells", "CellsLike", "as_frames", "as_frames_keep", "as_cells", "as_times",
           "common_origin"]

#: The largest finite float32.
_F32_MAX = float(np.finfo(np.float32).max)

#: VTK cell-type numbers of stm.h used below.
CELL_TRIANGLE = 5
CELL_POLYGON = 7


class Cells(NamedTuple):
    """Cells in the VTK layout of ``stm_encoder_set_mesh``.

    ``types`` holds one VTK cell-type number per cell (uint8; None means every cell is
    a polygon, a triangle when it has 3 points), ``offsets`` num_cells + 1 uint32
    entries from 0, and ``connectivity`` the uint32 point ids of cell c at
    ``connectivity[offsets[c]:offsets[c + 1]]``.
    """

    types: Optional[npt.NDArray[np.uint8]]
    offsets: npt.NDArray[np.uint32]
    connectivity: npt.NDArray[np.uint32]

    def as_triangles(self) -> Optional[npt.NDArray[np.uint32]]:
        """The cells as a [T, 3] array if every cell is a triangle, else None."""
        n = len(self.offsets) - 1
        if n == 0 or not np.array_equal(np.diff(self.offsets), np.full(n, 3)):
            return None
        if self.types is not None and not np.all(
            (self.types == CELL_TRIANGLE) | (self.types == CELL_POLYGON)
        ):
            return None
        return self.connectivity[: 3 * n].reshape(n, 3)


#: What the functions taking cells accept: a [T, 3] (or [T, k] polygon) integer
#: array or list of rows, a (types, offsets, connectivity) triple such as
#: :class:`Cells`, or None (as ``[]``: a point cloud).  How a tuple of three is read
#: is decided by :func:`as_cells`.
CellsLike = Union[npt.ArrayLike, Cells, tuple[Any, Any, Any], None]


def _float_array(data: Any, name: str) -> npt.NDArray[Any]:
    arr = np.asarray(data)
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.floating):
        if np.issubdtype(arr.dtype, np.integer) and arr.dtype != np.bool_:
            # Integer coordinates are exact in float32 up to 2**24; accept them.
            return arr
        raise TypeError(f"{name} must be a floating-point array, not {arr.dtype}")
    return arr


def _frames_shape(arr: Any, name: str, allow_single: bool,
                  num_vertices: Optional[int]) -> Any:
    """``arr`` as [F, V, 3] (a [V, 3] frame as [1, V, 3] when ``allow_single``), or an
    InvalidArgumentError naming the shape or the vertex count."""
    if arr.ndim == 2 and allow_single:
        arr = arr[np.newaxis]
    if arr.ndim != 3 or arr.shape[2] != 3:
        want = "[V, 3] or [n, V, 3]" if allow_single else "[F, V, 3]"
        raise InvalidArgumentError(f"{name} must have shape {want}, got {list(arr.shape)}")
    if num_vertices is not None and arr.shape[1] != num_vertices:
        raise InvalidArgumentError(
            f"{name} has {arr.shape[1]} vertices per frame, expected {num_vertices}")
    return arr


def as_frames(data: Any, name: str = "verts", *, allow_single: bool = False,
              num_vertices: Optional[int] = None) -> npt.NDArray[np.float32]:
    """``data`` as a C-contiguous float32 [F, V, 3] array (a [V, 3] frame becomes
    [1, V, 3] when ``allow_single``), checked finite."""
    arr = _frames_shape(_float_array(data, name), name, allow_single, num_vertices)
    with np.errstate(over="ignore"):
        out = np.ascontiguousarray(arr, dtype=np.float32)
    if not np.isfinite(out).all():
        bad = np.argwhere(~np.isfinite(out))[0]
        value = arr[tuple(bad)]
        if np.isfinite(value):
            raise InvalidArgumentError(
                f"{name} holds the coordinate {float(value):g} (frame {bad[0]}, vertex "
                f"{bad[1]}), beyond float32's range (|x| <= {_F32_MAX:g})")
        raise InvalidArgumentError(
            f"{name} holds a NaN or infinite coordinate (frame {bad[0]}, vertex {bad[1]})")
    return out


def keeps_float64(data: Any) -> bool:
    """True when ``data`` is a float64 (or wider floating) array or sequence, which
    the encoder and the metrics keep in double instead of converting to float32."""
    dtype = getattr(data, "dtype", None)
    if dtype is None:
        dtype = np.asarray(data).dtype
    return bool(np.issubdtype(dtype, np.floating) and np.dtype(dtype).itemsize >= 8)


def as_frames_keep(data: Any, name: str = "verts", *, allow_single: bool = False,
                   num_vertices: Optional[int] = None
                   ) -> Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]:
    """As :func:`as_frames`, but a float64 (or wider) input stays float64 (C order,
    checked finite): what the encoder pushes through ``stm_encoder_push_frames_f64``.
    Every other dtype becomes float32."""
    if not keeps_float64(data):
        return as_frames(data, name, allow_single=allow_single, num_vertices=num_vertices)
    arr = _frames_shape(np.asarray(data), name, allow_single, num_vertices)
    with np.errstate(over="ignore"):
        out = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(out).all():
        bad = np.argwhere(~np.isfinite(out))[0]
        raise InvalidArgumentError(
            f"{name} holds a NaN or infinite coordinate (frame {bad[0]}, vertex {bad[1]})")
    return out


def common_origin(frames: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
    """The per-axis midpoint of the bounding box of ``frames[0]`` in float64: the
    origin that float64 arrays are shifted by (in double) before a float32 metric,
    which the metrics do not depend on."""
    first = np.asarray(frames[0], dtype=np.float64).reshape(-1, 3)
    return np.asarray(0.5 * (first.min(axis=0) + first.max(axis=0)), dtype=np.float64)


def as_float32_number(value: Any, name: str) -> float:
    """``value`` (a real number) checked to be finite and within float32's range,
    which is how the exchange formats store it; returned as a Python float."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)) \
            or isinstance(value, (complex, np.complexfloating)):
        raise TypeError(f"{name} must be a real number, not {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v):
        raise InvalidArgumentError(f"{name}={v!r} is not finite")
    with np.errstate(over="ignore"):
        fits = bool(np.isfinite(np.float32(v)))
    if not fits:
        raise InvalidArgumentError(
            f"{name}={v:g} does not fit the file's float32 (|{name}| <= {_F32_MAX:g})")
    return v


def as_frame(data: Any, name: str = "verts") -> npt.NDArray[np.float32]:
    """``data`` as a C-contiguous float32 [V, 3] array, checked finite."""
    arr = _float_array(data, name)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidArgumentError(f"{name} must have shape [V, 3], got {list(arr.shape)}")
    frames = as_frames(arr, name, allow_single=True)
    return frames.reshape(frames.shape[1:])


def as_times(times: Any, num_frames: int) -> Optional[npt.NDArray[np.float64]]:
    """``times`` as float64 [num_frames], or None."""
    if times is None:
        return None
    arr = np.ascontiguousarray(times, dtype=np.float64)
    if arr.shape != (num_frames,):
        raise InvalidArgumentError(
            f"times must have shape [{num_frames}], got {list(arr.shape)}")
    if not np.isfinite(arr).all():
        raise InvalidArgumentError("times must be finite")
    return arr


def _index_array(data: Any, name: str, dtype: Any) -> npt.NDArray[Any]:
    arr = np.asarray(data)
    if arr.size == 0:
        return np.zeros(arr.shape, dtype=dtype)
    if not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"{name} must be an integer array, not {arr.dtype}")
    if arr.min() < 0 or arr.max() > np.iinfo(dtype).max:
        raise InvalidArgumentError(f"{name} holds a value out of range")
    return np.ascontiguousarray(arr, dtype=dtype)


def _vtk_triple(cells: tuple[Any, Any, Any]) -> Optional[tuple[Any, Any, Any]]:
    """The three parts of a plain 3-tuple as arrays when it reads as a
    (types, offsets, connectivity) triple, else None (see :func:`as_cells`)."""
    parts: list[Optional[npt.NDArray[Any]]] = []
    for k, item in enumerate(cells):
        if item is None and k == 0:
            parts.append(None)
            continue
        if item is None:
            return None
        try:
            arr = np.asarray(item)
        except ValueError:  # ragged nested sequences
            return None
        if arr.ndim != 1 or arr.dtype == object:
            return None
        parts.append(arr)
    types, offsets, _ = parts
    assert offsets is not None
    if types is not None and types.shape[0] != offsets.shape[0] - 1:
        return None
    return parts[0], parts[1], parts[2]


_CELLS_RULE = (
    "cells must be None, a [T, k] integer array (or a list or tuple of T rows of k >= 3 "
    "point ids each), a pystm.Cells, or a (types, offsets, connectivity) tuple of three "
    "1-D arrays with len(types) == len(offsets) - 1 (types may be None)")


# Point counts of VTK's solid cells, which a [C, k] array of rows may well mean.
_SOLID_POINTS = {5: "pyramids", 6: "wedges", 8: "hexahedra"}
_SOLID_TYPES = {5: 14, 6: 13, 8: 12}


def as_cells(cells: Any, num_vertices: Optional[int] = None) -> Cells:
    """Normalise a cell description to :class:`Cells` (see :data:`CellsLike`),
    checking point ids against ``num_vertices`` when given.

    The rule, without guessing:

    - ``None`` or anything without rows (``[]``, ``()``, ``np.zeros((0, 3))``): no
      cells, a point cloud;
    - a :class:`Cells` is always a (types, offsets, connectivity) triple;
    - a plain tuple of three items is a triple when ``types`` is None or 1-D,
      ``offsets`` and ``connectivity`` are 1-D and ``len(types) == len(offsets) - 1``;
    - anything else of rows, a list, a tuple or an array of T rows of k >= 3 point
      ids each, is T k-point polygons (triangles for k = 3).  Three rows of equal
      length, such as ``((0, 1, 2), (1, 2, 3), (2, 3, 0))``, are polygons: they
      never satisfy the triple's length rule;
    - any other tuple of three (three [T, 3] arrays, rows of different lengths) fits
      neither reading and is refused (InvalidArgumentError naming both).
    """
    if cells is None:
        return Cells(None, np.zeros(1, np.uint32), np.zeros(0, np.uint32))
    triple: Optional[tuple[Any, Any, Any]] = None
    if isinstance(cells, Cells):
        triple = (cells.types, cells.offsets, cells.connectivity)
    elif isinstance(cells, tuple) and len(cells) == 3:
        triple = _vtk_triple(cells)
        if triple is None:
            try:
                rows = np.asarray(cells)
            except ValueError:
                rows = None
            if rows is None or rows.ndim != 2:
                raise InvalidArgumentError(
                    "cells: this tuple of three is neither a (types, offsets, "
                    "connectivity) triple (three 1-D arrays, len(types) == len(offsets) "
                    "- 1) nor three polygons of the same point count; pass a pystm.Cells, "
                    "or stack the polygons into one [T, k] array (np.concatenate)")
    if triple is not None:
        types_in, offsets_in, conn_in = triple
        types = None if types_in is None else _index_array(types_in, "cell types", np.uint8)
        offsets = _index_array(offsets_in, "cell offsets", np.uint32)
        conn = _index_array(conn_in, "connectivity", np.uint32)
        if offsets.ndim != 1 or offsets.size < 1 or offsets[0] != 0:
            raise InvalidArgumentError("cell offsets must be 1-D, num_cells + 1 entries from 0")
        if np.any(np.diff(offsets.astype(np.int64)) < 0):
            raise InvalidArgumentError("cell offsets must not decrease")
        if conn.ndim != 1 or conn.size < offsets[-1]:
            raise InvalidArgumentError("connectivity must be 1-D and hold offsets[-1] ids")
        if types is not None and types.shape != (offsets.size - 1,):
            raise InvalidArgumentError("cell types must hold one entry per cell")
        conn = conn[: int(offsets[-1])]
    else:
        try:
            arr = _index_array(cells, "cells", np.uint32)
        except ValueError as e:
            if isinstance(e, InvalidArgumentError):
                raise
            # numpy refuses ragged rows: polygons of different sizes need offsets.
            raise InvalidArgumentError(
                f"cells: rows of different lengths; {_CELLS_RULE}") from None
        if arr.size == 0 and arr.ndim in (1, 2) and arr.shape[0] == 0:
            # No rows at all: [] means what np.zeros((0, 3)) and None mean.
            return as_cells(None)
        if arr.ndim != 2 or arr.shape[1] < 3:
            raise InvalidArgumentError(
                f"cells must be a [T, 3] triangle array (or [T, k] polygons, or a "
                f"(types, offsets, connectivity) tuple), got shape {list(arr.shape)}")
        n, k = arr.shape
        if k in _SOLID_POINTS:
            # The rule stands (k-point polygons), but [C, 8] is also how meshio and
            # solvers hand out hexahedra: say so, once per call, rather than let a
            # volume mesh pass as polygons in silence (its edges, faces and the arrays'
            # mesh prediction would be those of polygons).
            warnings.warn(
                f"cells: {n} rows of {k} point ids are taken as {k}-point polygons; if "
                f"they are {_SOLID_POINTS[k]}, pass VTK cells instead: "
                f"pystm.Cells(np.full({n}, {_SOLID_TYPES[k]}, np.uint8), "
                f"np.arange(0, {k} * {n} + 1, {k}), rows.ravel())",
                UserWarning, stacklevel=3)
        types = None
        offsets = np.arange(0, (n + 1) * k, k, dtype=np.uint32)
        conn = np.ascontiguousarray(arr.reshape(-1))
    if num_vertices is not None and conn.size and int(conn.max()) >= num_vertices:
        raise InvalidArgumentError(
            f"cells use point id {int(conn.max())} but there are {num_vertices} vertices")
    return Cells(types, offsets, conn)
