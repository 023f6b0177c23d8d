"""Decoding: :func:`open` returns a random-access :class:`Reader` of a ``.stm`` stream."""

from __future__ import annotations

import operator
import os
from dataclasses import dataclass
from types import TracebackType
from typing import (TYPE_CHECKING, Any, BinaryIO, Iterator, Optional, SupportsIndex, Union,
                    cast, overload)

import numpy as np
import numpy.typing as npt

from . import _core
from ._arrays import Cells
from ._encode import _PARAMS
from ._errors import BadStateError
from ._fields import ArrayMap, ArrayReader, ArrayStats
from ._stats import ErrorStats

if TYPE_CHECKING:
    import pyvista  # type: ignore[import-not-found, unused-ignore]
    from vtkmodules.vtkCommonDataModel import (  # type: ignore[import-not-found, unused-ignore]
        vtkUnstructuredGrid)

__all__ = ["Group", "Segment", "Reader", "open"]

#: What a read returns: float32 frames, or float64 for a file of float64 input.
Frames = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]

#: What :func:`open` reads: a path, the bytes of a stream, or a binary file object.
Source = Union[str, "os.PathLike[str]", bytes, bytearray, memoryview, BinaryIO]


@dataclass(frozen=True)
class Group:
    """One vertex group of a temporal segment: its vertex count and the number of PCA
    components kept for it (Section 4.4)."""

    num_vertices: int
    num_components: int


@dataclass(frozen=True)
class Segment:
    """One temporal segment of a stream (stm_decoder_segment_info).

    ``case`` is 0 for a fixed block, 1..4 for the cases I..IV of the paper's Section
    4.5; ``codec`` the payload codec id (docs/format.md); ``bytes`` the size of the
    segment's chunk in the stream; ``stats`` what the encoder recorded for it
    (:class:`pystm.ErrorStats`, ``recorded`` False before format 1.2).
    """

    index: int
    first_frame: int
    num_frames: int
    bytes: int
    case: int
    codec: int
    groups: tuple[Group, ...]
    stats: Optional[ErrorStats] = None

    @property
    def frames(self) -> range:
        """The frame indices of the segment."""
        return range(self.first_frame, self.first_frame + self.num_frames)


class Reader:
    """Random-access reader of a ``.stm`` stream (stm_decoder); see :func:`open`.

    ``len(reader)`` is the number of readable frames; ``reader[t]`` decodes frame t
    (negative indices count from the end) as a new [V, 3] array, and
    ``reader[a:b:s]`` (or a sequence of indices) a [n, V, 3] array; iterating
    yields the frames in order.  Frames are float64 when the file records float64
    input (:attr:`input_precision` 64: ``stm_decoder_read_frames_f64``, each
    segment's origin added in double), float32 otherwise (:attr:`dtype`).  A segment is decoded once and kept, so stepping
    through its frames is cheap.  A reader may be shared between threads (calls are
    serialised); use one reader per thread to decode in parallel, or ``threads`` > 1
    (``stm_decoder_set_threads``): the reader's own worker threads then decode the
    vertex groups of a segment and the frames of a slice in parallel, to the same bits.
    """

    def __init__(self, source: Source, threads: int = 1) -> None:
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise ValueError(f"threads must be an integer of at least 1, not {threads!r}")
        self._dec = _core.Decoder()
        self._dec.set_threads(threads)
        if not isinstance(source, (bytes, bytearray, memoryview, str, os.PathLike)) and \
                callable(getattr(source, "read", None)):
            source = source.read()  # a binary file-like object: read it whole
            if not isinstance(source, bytes):
                raise TypeError("the file-like object must be opened in binary mode")
        if isinstance(source, (bytes, bytearray, memoryview)):
            # open_memory borrows the buffer: keep an immutable bytes object alive.
            self._dec.open_memory(bytes(source) if not isinstance(source, bytes) else source)
            self._name = "<memory>"
        elif isinstance(source, (str, os.PathLike)):
            self._name = os.fsdecode(os.fspath(source))
            self._dec.open_file(self._name)
        else:
            raise TypeError("source must be a path, a bytes-like object or a binary file")
        self._num_frames = int(self._dec.num_frames())
        self._segments: Optional[list[Segment]] = None
        self._precision = int(self._dec.input_precision())
        self._f64 = self._precision == 64
        self._arrays: Optional[list[ArrayReader]] = None

    # -- sequence protocol -------------------------------------------------------
    def _check_open(self, what: str) -> None:
        # A closed reader answers nothing (not even from what it cached).
        if self._dec.closed:
            raise BadStateError(f"{what}: the reader is closed", 7)

    def __len__(self) -> int:
        self._check_open("len")
        return self._num_frames

    def _read_frame(self, t: int) -> Frames:
        return self._dec.read_frame_f64(t) if self._f64 else self._dec.read_frame(t)

    def _read_frames(self, first: int, count: int) -> Frames:
        if self._f64:
            return self._dec.read_frames_f64(first, count)
        return self._dec.read_frames(first, count)

    def _read_indices(self, idx: npt.NDArray[np.uint64]) -> Frames:
        return self._dec.read_indices_f64(idx) if self._f64 else self._dec.read_indices(idx)

    @overload
    def __getitem__(self, index: int) -> Frames: ...
    @overload
    def __getitem__(self, index: Union[slice, "npt.ArrayLike"]) -> Frames: ...

    def __getitem__(self, index: object) -> Frames:
        """Frame ``index`` as [V, 3], or the frames of a slice, of a sequence or
        integer array of frame indices (negative ones count from the end; an empty one
        gives [0, V, 3]; an array of shape S gives [*S, V, 3]) or of a boolean mask of
        len(reader) entries, as [n, V, 3]: float32, or float64 when
        :attr:`input_precision` is 64, decoded straight into a new array,
        as numpy indexes the first axis.  IndexError for an index out of range."""
        self._check_open("reader[...]")
        n = self._num_frames
        if isinstance(index, slice):
            start, stop, step = index.indices(n)
            if step == 1:
                return self._read_frames(start, max(0, stop - start))
            return self._read_indices(np.arange(start, stop, step, dtype=np.uint64))
        if isinstance(index, tuple):
            raise TypeError("reader[a, b]: multi-axis indexing is not supported; select "
                            "frames with an int, a slice, a list or an array (reader[t]), "
                            "then index the returned array (reader[t][v])")
        if not isinstance(index, (bool, np.bool_)):
            try:
                # An int, a numpy integer, a 0-d integer array: anything with __index__.
                t = operator.index(cast(SupportsIndex, index))
            except TypeError:
                pass
            else:
                if not -n <= t < n:
                    raise IndexError(f"frame index {t} is out of range for {n} frames")
                return self._read_frame(t + n if t < 0 else t)
        idx = self._frame_indices(index)
        frames = self._read_indices(np.ascontiguousarray(idx.reshape(-1), dtype=np.uint64))
        return frames.reshape(idx.shape + frames.shape[1:])

    def _frame_indices(self, index: object) -> npt.NDArray[np.int64]:
        """An index array or mask as non-negative frame indices, checked in range."""
        n = self._num_frames
        if isinstance(index, list) and len(index) == 0:
            return np.zeros(0, np.int64)  # numpy: a[[]] is empty
        idx = np.asarray(index)
        if idx.ndim == 0:
            raise TypeError("frame indices must be an int, a slice, a boolean mask or a "
                            f"sequence or array of integers, not {type(index).__name__}")
        if idx.dtype == np.bool_:
            if idx.shape != (n,):
                raise IndexError(f"a boolean index must have shape ({n},) for {n} frames, "
                                 f"not {idx.shape}")
            return np.flatnonzero(idx).astype(np.int64)
        if not np.issubdtype(idx.dtype, np.integer):
            raise TypeError("frame indices must be an int, a slice, a boolean mask or a "
                            f"sequence or array of integers, not {type(index).__name__} "
                            f"of {idx.dtype}")
        if idx.size:
            lo, hi = int(idx.min()), int(idx.max())
            bad = lo if lo < -n else hi if hi >= n else None
            if bad is not None:
                raise IndexError(f"frame index {bad} is out of range for {n} frames")
        wide = idx.astype(np.int64)
        return np.where(wide < 0, wide + n, wide)

    def __iter__(self) -> Iterator[Frames]:
        self._check_open("iter")
        return self._frames()

    def _frames(self) -> Iterator[Frames]:
        for t in range(self._num_frames):
            yield self._read_frame(t)

    def read(self, first: int = 0, count: Optional[int] = None) -> Frames:
        """``count`` consecutive frames from ``first`` (default: to the end) as
        [count, V, 3] (stm_decoder_read_frames; float64 through
        stm_decoder_read_frames_f64 when :attr:`input_precision` is 64)."""
        self._check_open("read")
        if count is None:
            count = self._num_frames - first
        if first < 0 or count < 0 or first + count > self._num_frames:
            raise IndexError("frame range out of range")
        return self._read_frames(first, count)

    # -- facts about the stream --------------------------------------------------
    @property
    def num_frames(self) -> int:
        """Number of readable frames (complete segments only), as len()."""
        self._check_open("num_frames")
        return self._num_frames

    @property
    def input_precision(self) -> int:
        """64 if the file records float64 input (any segment pushed as float64), 32
        otherwise and for files before format 1.2 (stm_decoder_input_precision)."""
        self._check_open("input_precision")
        return self._precision

    @property
    def dtype(self) -> "np.dtype[np.floating[Any]]":
        """The dtype of the frames this reader returns: float64 when
        :attr:`input_precision` is 64, else float32."""
        self._check_open("dtype")
        return np.dtype(np.float64) if self._f64 else np.dtype(np.float32)

    @property
    def stats(self) -> ErrorStats:
        """What the encoder recorded for the whole file (stm_decoder_stats: every
        segment's record combined; ``recorded`` False unless every segment has one).
        Reads every segment chunk, decodes none."""
        self._check_open("stats")
        return ErrorStats._from_core(self._dec.stats())

    def segment_stats(self, segment: int) -> ErrorStats:
        """What the encoder recorded for segment ``segment``
        (stm_decoder_segment_stats); negative indices count from the end."""
        self._check_open("segment_stats")
        return ErrorStats._from_core(self._dec.segment_stats(self._segment_index(segment)))

    @property
    def num_vertices(self) -> int:
        """Vertices per frame."""
        self._check_open("num_vertices")
        return int(self._dec.num_vertices())

    @property
    def times(self) -> npt.NDArray[np.float64]:
        """The time of every readable frame, float64 [F]."""
        self._check_open("times")
        return self._dec.get_times()

    @property
    def cells(self) -> Cells:
        """The cells as a (types, offsets, connectivity) :class:`Cells` triple."""
        self._check_open("cells")
        types, offsets, conn = self._dec.get_cells()
        return Cells(types, offsets, conn)

    @property
    def faces(self) -> npt.NDArray[np.uint32]:
        """The cells as a [T, 3] uint32 triangle array; ValueError unless every cell
        is a triangle (use :attr:`cells` then)."""
        self._check_open("faces")
        tris = self.cells.as_triangles()
        if tris is None:
            if self._dec.num_cells() == 0:
                return np.zeros((0, 3), np.uint32)
            raise ValueError("not every cell is a triangle; use Reader.cells")
        return tris

    @property
    def is_truncated(self) -> bool:
        """True if the stream has no valid index (a file cut short): only its
        complete segments are readable."""
        self._check_open("is_truncated")
        return bool(self._dec.is_truncated())

    @property
    def format_version(self) -> tuple[int, int]:
        """The stream's format version (major, minor)."""
        self._check_open("format_version")
        v = int(self._dec.format_version())
        return (v >> 8, v & 0xFF)

    @property
    def connectivity_bytes(self) -> int:
        """Bytes the connectivity takes in the stream (its CONN chunk)."""
        self._check_open("connectivity_bytes")
        return int(self._dec.connectivity_bytes())

    @property
    def connectivity_encoding(self) -> int:
        """How the connectivity is coded (its CONN chunk's encoding, docs/format.md):
        1 the cell arrays deflated, 2 range coded in their order, 3 the traversal coder
        of a reordered triangle mesh (``reorder``), 4 the order-keeping traversal coder
        (stm_decoder_connectivity_encoding)."""
        self._check_open("connectivity_encoding")
        return int(self._dec.connectivity_encoding())

    @property
    def params(self) -> dict[str, float]:
        """The encoder parameters recorded in the stream, by name."""
        self._check_open("params")
        out = {}
        for name, info in _PARAMS.items():
            value = self._dec.get_param(info.id)
            if value is not None:
                out[name] = float(value)
        return out

    # -- arrays (format 1.3) ------------------------------------------------------
    def _array_list(self) -> list[ArrayReader]:
        if self._arrays is None:
            self._arrays = [ArrayReader(self, i, self._dec.array_info(i))
                            for i in range(int(self._dec.num_arrays()))]
        return self._arrays

    @property
    def arrays(self) -> tuple[ArrayReader, ...]:
        """Every array of the file (point and cell data) in declaration order, as
        :class:`pystm.ArrayReader` (empty for files before format 1.3)."""
        self._check_open("arrays")
        return tuple(self._array_list())

    @property
    def point_data(self) -> ArrayMap:
        """The point arrays by name: a mapping of lazy per-frame
        :class:`pystm.ArrayReader` (``reader.point_data["U"][t]``: frame t's values,
        [V, C] in the array's dtype)."""
        self._check_open("point_data")
        return ArrayMap([a for a in self._array_list() if a.association == "point"])

    @property
    def cell_data(self) -> ArrayMap:
        """The cell arrays by name, as :attr:`point_data` ([num_cells, C] per frame)."""
        self._check_open("cell_data")
        return ArrayMap([a for a in self._array_list() if a.association == "cell"])

    @property
    def original_point_ids(self) -> Optional[npt.NDArray[np.uint32]]:
        """For a file written with ``reorder=2`` (``STM_PARAM_REORDER``), the input id
        of every vertex of the file (decoded vertex v was input vertex ``ids[v]``),
        [V] uint32; None for a file that keeps the input's order or records no ids
        (``reorder=1``)."""
        self._check_open("original_point_ids")
        a = self.point_data.get("stm_original_point_ids")
        if a is None:
            return None
        return np.asarray(a[0]).reshape(-1).astype(np.uint32, copy=False)

    def to_input_order(self, frames: npt.ArrayLike) -> Frames:
        """Frames read from this file ([V, 3] or [..., V, 3]) put back in the input's
        vertex order, as a new array: ``out[..., ids[v], :] = frames[..., v, :]``
        (:attr:`original_point_ids`).  A file in the input's order gives a copy.
        ValueError for a reordered file without ids (``reorder=1``) or frames of another
        vertex count."""
        self._check_open("to_input_order")
        x = np.asarray(frames)
        if x.ndim < 2 or x.shape[-2:] != (self.num_vertices, 3):
            raise ValueError(f"frames of shape [..., {self.num_vertices}, 3] expected, "
                             f"not {list(x.shape)}")
        ids = self.original_point_ids
        if ids is None:
            if self.params.get("reorder", 0):
                raise ValueError("the file was reordered without its input ids (reorder=1): "
                                 "its vertices cannot be put back in the input's order")
            return x.copy()
        out = np.empty_like(x)
        out[..., ids, :] = x
        return out

    @property
    def array_stats(self) -> tuple[ArrayStats, ...]:
        """What the file records of every array (:class:`pystm.ArrayStats`: bytes,
        bound, errors; ``stm_decoder_array_stats``, reads every segment's array
        chunks, decodes none), in declaration order."""
        self._check_open("array_stats")
        return tuple(a.stats for a in self._array_list())

    @property
    def segments(self) -> list[Segment]:
        """The temporal segments with their groups (each segment's chunk is read and
        CRC-checked: CorruptDataError for a damaged one)."""
        self._check_open("segments")
        if self._segments is None:
            segs = []
            for s in range(int(self._dec.num_segments())):
                first, n, nbytes, case, codec, ngroups = self._dec.segment_info(s)
                groups = tuple(Group(*self._dec.segment_group(s, g)) for g in range(ngroups))
                stats = ErrorStats._from_core(self._dec.segment_stats(s))
                segs.append(Segment(s, first, n, nbytes, case, codec, groups, stats))
            self._segments = segs
        return list(self._segments)

    def segment_labels(self, segment: int) -> npt.NDArray[np.uint32]:
        """The vertex-group label (0-based) of every vertex in segment ``segment``,
        uint32 [V]."""
        self._check_open("segment_labels")
        return self._dec.segment_labels(self._segment_index(segment))

    def _segment_index(self, segment: int) -> int:
        segment = operator.index(segment)
        count = int(self._dec.num_segments())
        if segment < 0:
            segment += count
        if not 0 <= segment < count:
            raise IndexError(f"segment {segment} out of range for {count} segments")
        return segment

    # -- handing a frame to VTK and PyVista -----------------------------------------
    def _frame_parts(self, frame: int, what: str
                     ) -> tuple[Frames, Cells, dict[str, npt.NDArray[Any]],
                                dict[str, npt.NDArray[Any]]]:
        self._check_open(what)
        t = operator.index(frame)
        n = self._num_frames
        if not -n <= t < n:
            raise IndexError(f"frame index {t} is out of range for {n} frames")
        arrays = self._array_list()
        return (self[t], self.cells,
                {a.name: a[t] for a in arrays if a.association == "point"},
                {a.name: a[t] for a in arrays if a.association == "cell"})

    def to_vtk(self, frame: int) -> "vtkUnstructuredGrid":
        """Frame ``frame`` (negative counts from the end) as a new
        ``vtkUnstructuredGrid`` of VTK's ``vtk`` package: its points (float64 for a
        file of float64 input, else float32), the cells with their VTK types, and
        every point and cell array of the frame under its name in its dtype (VTK
        arrays of the matching type), every value copied.  ImportError (saying
        ``pip install vtk``) when VTK is not installed."""
        from ._vtk import grid
        return grid(*self._frame_parts(frame, "to_vtk"))

    def to_pyvista(self, frame: int) -> "pyvista.UnstructuredGrid":
        """Frame ``frame`` as a new ``pyvista.UnstructuredGrid``, as :meth:`to_vtk`
        makes it (``grid.points``, ``grid.celltypes``, ``grid.point_data[name]``...).
        ImportError (saying ``pip install pyvista``) when PyVista is not installed."""
        from ._vtk import pyvista_grid
        return pyvista_grid(*self._frame_parts(frame, "to_pyvista"))

    # -- lifetime ----------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True after :meth:`close`."""
        return bool(self._dec.closed)

    def close(self) -> None:
        """Close the stream and release the decoder (and the bytes it borrowed).
        Later reads, len() and every query but :attr:`closed` raise BadStateError.
        Closing twice is allowed."""
        self._dec.close()

    def __enter__(self) -> "Reader":
        return self

    def __exit__(self, exc_type: Optional[type[BaseException]],
                 exc: Optional[BaseException], tb: Optional[TracebackType]) -> None:
        self.close()

    def __repr__(self) -> str:
        if self.closed:
            return "<pystm.Reader closed>"
        try:
            n = len(self._array_list())
        except Exception:  # a damaged declaration: the reads will say so
            n = 0
        return (f"<pystm.Reader {self._name!r}: {self._num_frames} frames, "
                f"{self.num_vertices} vertices" + (f", {n} arrays>" if n else ">"))


def open(source: Source, threads: int = 1) -> Reader:
    """Open a ``.stm`` stream from a path, from bytes (kept alive by the reader; a
    bytearray or memoryview is copied once), or from a binary file object (read whole).
    ``threads``: worker threads of the reader's decoder (see :class:`Reader`).

    Raises STMIOError (cannot open), CorruptDataError, TruncatedError (not even the
    header is complete) or UnsupportedError (newer format).
    """
    return Reader(source, threads)
