"""Reading and writing PC2, MDD, OBJ and OBJ-sequence animations; meshio's cell
names (``MESHIO_CELL_TYPES``: meshio name to VTK type, ``MESHIO_NAMES`` the other way,
quadratic cells included, and ``meshio_cells`` for meshio's cell blocks of VTK cells).

These call the C readers and writers of anim_io/, the same parsers the
``stm`` command-line tool uses, and return numpy arrays: frames as float32 [F, V, 3],
faces as uint32 [T, 3] (or a :class:`pystm.Cells` triple for quads and polygons).
Writers write a temporary ``PATH.XXXXXXXX.partial`` of their own and rename it on
success.  Errors raise
:class:`pystm.FormatError` (malformed file), :class:`pystm.STMIOError` (cannot read or
write), :class:`pystm.InvalidArgumentError` and their relatives.
"""

from __future__ import annotations

import operator
import os
from dataclasses import dataclass
from typing import Any, Optional, Union

import numpy as np
import numpy.typing as npt

from . import _core
from ._arrays import (_F32_MAX, Cells, CellsLike, as_cells, as_float32_number, as_frame,
                      as_frames)
from ._errors import FormatError, InvalidArgumentError
from ._series import MESHIO_CELL_TYPES, MESHIO_NAMES, meshio_cells

__all__ = ["CacheInfo", "Animation", "read_pc2", "read_mdd", "read_obj_sequence",
           "read_animation", "read_obj", "read_obj_cells", "parse_obj", "write_pc2",
           "write_mdd", "write_obj", "write_obj_sequence", "load",
           "MESHIO_CELL_TYPES", "MESHIO_NAMES", "meshio_cells"]

PathLike = Union[str, "os.PathLike[str]"]

_FORMATS = {
    "auto": _core.AIO_FORMAT_AUTO,
    "pc2": _core.AIO_FORMAT_PC2,
    "mdd": _core.AIO_FORMAT_MDD,
    "obj-sequence": _core.AIO_FORMAT_OBJ_SEQUENCE,
}


@dataclass(frozen=True)
class CacheInfo:
    """What a point cache says besides its frames.

    ``format`` is "pc2", "mdd" or "obj-sequence"; ``times`` the time of each frame
    (PC2: start + i * rate; MDD: its time table; OBJ sequences: 0, 1, 2, ...);
    ``has_times`` False for OBJ sequences; ``start`` and ``rate`` the PC2 header
    fields (0 for other formats); ``cells`` the mesh of an OBJ sequence, else None;
    ``num_frames`` the frame count of the whole file (more than were read when
    ``first``/``count`` cut a range).
    """

    format: str
    times: npt.NDArray[np.float64]
    has_times: bool
    start: float
    rate: float
    cells: Optional[Cells] = None
    num_frames: int = 0


@dataclass(frozen=True)
class Animation:
    """An animation loaded by :func:`load`: float32 [F, V, 3] frames, the mesh's
    cells, and one time per frame."""

    verts: npt.NDArray[np.float32]
    cells: Cells
    times: npt.NDArray[np.float64]

    @property
    def faces(self) -> npt.NDArray[np.uint32]:
        """The cells as [T, 3] triangles (ValueError if some cell is not one)."""
        tris = self.cells.as_triangles()
        if tris is None:
            raise ValueError("not every cell is a triangle; use Animation.cells")
        return tris


def _path(path: PathLike) -> str:
    return os.fsdecode(os.fspath(path))


def _cells_of(t: tuple[Any, Any, Any]) -> Cells:
    return Cells(t[0], t[1], t[2])


def read_animation(path: PathLike, format: str = "auto", first: int = 0,
                   count: Optional[int] = None
                   ) -> tuple[npt.NDArray[np.float32], CacheInfo]:
    """Read an animation: ``(verts [F, V, 3] float32, CacheInfo)``.

    ``format`` is "auto" (from the path and signature: a directory, a glob pattern or
    a .obj path is an OBJ sequence, .pc2 or the PC2 signature is PC2, .mdd is MDD),
    "pc2", "mdd" or "obj-sequence".  ``first`` and ``count`` read only the frames
    ``first .. first + count - 1`` (count None: to the end; cut at the end).
    """
    if format not in _FORMATS:
        raise ValueError(f"format must be one of {', '.join(_FORMATS)}, not {format!r}")
    if first < 0 or (count is not None and count < 0):
        raise ValueError("first and count must not be negative")
    d = _core.read_animation(_path(path), _FORMATS[format], int(first),
                             -1 if count is None else int(count))
    mesh = d["mesh"]
    info = CacheInfo(d["format"], d["times"], bool(d["has_times"]), float(d["start"]),
                     float(d["rate"]), None if mesh is None else _cells_of(mesh[1:]),
                     int(d["num_frames"]))
    return d["verts"], info


def read_pc2(path: PathLike, first: int = 0, count: Optional[int] = None
             ) -> tuple[npt.NDArray[np.float32], CacheInfo]:
    """Read a POINTCACHE2 file: ``(verts [F, V, 3] float32, CacheInfo)``; ``first``
    and ``count`` as in :func:`read_animation`."""
    return read_animation(path, "pc2", first, count)


def read_mdd(path: PathLike, first: int = 0, count: Optional[int] = None
             ) -> tuple[npt.NDArray[np.float32], CacheInfo]:
    """Read an MDD file: ``(verts [F, V, 3] float32, CacheInfo)``; ``first`` and
    ``count`` as in :func:`read_animation`."""
    return read_animation(path, "mdd", first, count)


def read_obj_sequence(path: PathLike) -> tuple[npt.NDArray[np.float32], Cells]:
    """Read a directory of OBJ frames or a glob pattern (natural order):
    ``(verts [F, V, 3] float32, cells of the first frame)``.  Every frame must
    have the same vertex count and faces (else MismatchError)."""
    verts, info = read_animation(path, "obj-sequence")
    assert info.cells is not None
    return verts, info.cells


def read_obj_cells(path: PathLike) -> tuple[npt.NDArray[np.float32], Cells]:
    """Read an OBJ mesh with any faces: ``(positions [V, 3] float32, Cells)``."""
    pos, types, offsets, conn = _core.read_obj(_path(path))
    return pos, Cells(types, offsets, conn)


def read_obj(path: PathLike) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint32]]:
    """Read a triangle OBJ mesh: ``(positions [V, 3] float32, faces [T, 3] uint32)``
    with 0-based indices.  FormatError if a face is not a triangle (see
    :func:`read_obj_cells`)."""
    pos, cells = read_obj_cells(path)
    tris = cells.as_triangles()
    if tris is None:
        if len(cells.offsets) == 1:
            return pos, np.zeros((0, 3), np.uint32)
        raise FormatError(f"{_path(path)}: not every face is a triangle; use read_obj_cells")
    return pos, tris


def parse_obj(text: Union[str, bytes], name: str = "<string>"
              ) -> tuple[npt.NDArray[np.float32], Cells]:
    """Parse OBJ text held in memory: ``(positions [V, 3] float32, Cells)``."""
    data = text.encode() if isinstance(text, str) else bytes(text)
    pos, types, offsets, conn = _core.parse_obj(data, name)
    return pos, Cells(types, offsets, conn)


def _writable_frames(verts: npt.ArrayLike) -> npt.NDArray[np.float32]:
    xyz = as_frames(verts)
    if xyz.shape[1] == 0:
        raise InvalidArgumentError("verts must hold at least one vertex per frame")
    return xyz


def write_pc2(path: PathLike, verts: npt.ArrayLike, start: float = 0.0,
              rate: float = 1.0) -> None:
    """Write [F, V, 3] frames as a POINTCACHE2 file with the given start frame and
    sample rate.  The header stores both as float32: a NaN, an infinity or a value
    beyond float32's range (which the readers refuse) raises InvalidArgumentError
    naming the argument, before any file is created."""
    start_ = as_float32_number(start, "start")
    rate_ = as_float32_number(rate, "rate")
    xyz = _writable_frames(verts)
    _core.write_pc2(_path(path), xyz, start_, rate_)


def write_mdd(path: PathLike, verts: npt.ArrayLike,
              times: Optional[npt.ArrayLike] = None) -> None:
    """Write [F, V, 3] frames as an MDD file (LightWave / Blender point cache) with
    one float32 time per frame (default 0, 1, 2, ...), through a temporary ``PATH.XXXXXXXX.partial``.
    A time that is NaN, infinite or beyond float32's range (which the readers
    refuse) raises InvalidArgumentError naming it, before any file is created."""
    xyz = _writable_frames(verts)
    if xyz.shape[0] == 0:
        raise InvalidArgumentError("verts must hold at least one frame (MDD)")
    t = None
    if times is not None:
        t64 = np.asarray(times, dtype=np.float64)
        if t64.shape != (xyz.shape[0],):
            raise InvalidArgumentError(
                f"times must have one value per frame ({xyz.shape[0]}), not shape "
                f"{t64.shape}")
        with np.errstate(over="ignore", invalid="ignore"):
            t = np.ascontiguousarray(t64.astype(np.float32))
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise InvalidArgumentError(
                f"times[{bad[0]}] = {t64[bad[0]]:g} is not a finite float32 (MDD stores "
                f"float32 times, |t| <= {_F32_MAX:g})")
    _core.write_mdd(_path(path), xyz, t)


def write_obj(path: PathLike, verts: npt.ArrayLike, cells: CellsLike = None) -> None:
    """Write one [V, 3] frame as an OBJ file, with the faces of ``cells`` (a [T, 3]
    array, a (types, offsets, connectivity) triple, or None for points only)."""
    xyz = as_frame(verts)
    if xyz.shape[0] == 0:
        raise InvalidArgumentError("verts must hold at least one vertex")
    c = as_cells(cells, xyz.shape[0])
    _core.write_obj(_path(path), xyz, c.types, c.offsets, c.connectivity)


def write_obj_sequence(directory: PathLike, verts: npt.ArrayLike, cells: CellsLike,
                       first_index: int = 0) -> None:
    """Write [F, V, 3] frames as DIR/frame_00000.obj, frame_00001.obj, ... (numbered
    from ``first_index``, a non-negative integer).  DIR must not exist or be empty."""
    if isinstance(first_index, (bool, np.bool_)):
        raise TypeError("first_index must be an integer, not bool")
    first = operator.index(first_index)
    if not 0 <= first <= 2**63 - 1:
        raise InvalidArgumentError(f"first_index={first} must be a non-negative integer")
    xyz = _writable_frames(verts)
    c = as_cells(cells, xyz.shape[1])
    _core.write_obj_sequence(_path(directory), xyz, c.types, c.offsets, c.connectivity,
                             first)


def load(mesh: PathLike, cache: Optional[PathLike] = None, first: int = 0,
         count: Optional[int] = None) -> Animation:
    """Load an animation as the ``stm`` tool does: the cells from the OBJ ``mesh`` and
    the frames from ``cache`` (PC2, MDD or OBJ sequence, format from the path), or,
    without ``cache``, an OBJ sequence at ``mesh`` (directory or glob pattern).
    ``first`` and ``count`` cut a range of frames (see :func:`read_animation`).
    InvalidArgumentError if the vertex counts differ."""
    if cache is None:
        verts, info = read_animation(mesh, "auto", first, count)
        if info.cells is None:
            raise InvalidArgumentError(f"{_path(mesh)} has no mesh: give an OBJ file")
        return Animation(verts, info.cells, info.times)
    pos, cells = read_obj_cells(mesh)
    verts, info = read_animation(cache, "auto", first, count)
    if verts.shape[1] != pos.shape[0]:
        raise InvalidArgumentError(
            f"{_path(cache)} has {verts.shape[1]} vertices but {_path(mesh)} has "
            f"{pos.shape[0]}")
    return Animation(verts, cells, info.times)
