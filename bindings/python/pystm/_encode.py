"""Encoding: :func:`encode`, :func:`encode_file` and the streaming :class:`Encoder`."""

from __future__ import annotations

import os
import warnings
from types import TracebackType
from typing import Any, BinaryIO, NamedTuple, Optional, Union, cast

import numpy as np
import numpy.typing as npt

from . import _blas, _core
from ._arrays import CellsLike, as_cells, as_frames_keep, as_times
from ._errors import (BadStateError, InvalidArgumentError, TargetMissedError,
                      TargetMissedWarning)
from ._fields import DTYPES as _DTYPE_IDS
from ._fields import (_ASSOC, ArraysLike, ArrayStats, BoundsLike, _Decl, _stats_from,
                      batch_values, check_static, declare_full, declare_stream)
from ._stats import ErrorStats
from .metrics import NormalError

__all__ = ["ParamInfo", "parameters", "Encoder", "Encoded", "encode", "encode_file"]

PathLike = Union[str, "os.PathLike[str]"]


class ParamInfo(NamedTuple):
    """One encoder parameter of stm.h: its ``STM_PARAM_*`` number, keyword name,
    valid range and default (read from the linked libstm)."""

    id: int
    name: str
    min: float
    max: float
    default: float


_PARAMS: dict[str, ParamInfo] = {
    row[1]: ParamInfo(*row) for row in _core.param_table()
}


def parameters() -> dict[str, ParamInfo]:
    """The encoder parameters by keyword name ("mode", "omega", ...), with their
    ranges and defaults as the linked libstm reports them (stm_param_bounds)."""
    return dict(_PARAMS)


def _param_doc() -> str:
    return "\n".join(
        f"        {p.name}: default {p.default:g}, range [{p.min:g}, {p.max:g}]"
        for p in _PARAMS.values()
    )


# Names accepted for the two enumerated parameters, as libstm names them
# (stm_codec_name, stm_mode_name); "libstm" is the trajectory codec's former name.
_NAMED = {
    "codec": {name: id_ for id_, name in _core.codec_names().items()},
    "mode": {name: id_ for id_, name in _core.mode_names().items()},
}
_NAMED["codec"]["libstm"] = _NAMED["codec"]["trajectory"]


def _resolve_params(params: dict[str, Any]) -> list[tuple[int, float]]:
    out = []
    for key, value in params.items():
        # `lambda` is a Python keyword: accept lambda_ too.
        name = "lambda" if key == "lambda_" else key
        if name in _NAMED and isinstance(value, str):
            if value not in _NAMED[name]:
                raise InvalidArgumentError(
                    f"{name}={value!r}: expected one of {', '.join(_NAMED[name])}")
            value = _NAMED[name][value]
        info = _PARAMS.get(name)
        if info is None:
            raise TypeError(
                f"unknown encoder parameter {key!r}; known: {', '.join(_PARAMS)}")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise TypeError(f"parameter {key} must be a number, not {type(value).__name__}")
        out.append((info.id, float(value)))
    return out


class Encoder:
    """Streaming encoder (stm_encoder): frames are pushed in batches of any size and
    written as blocks complete, so memory stays bounded by one block.

    ``output`` is a path (written as a temporary PATH.XXXXXXXX.partial and renamed on
    success) or a binary
    file-like object with ``write(bytes)`` (it is not closed).  ``cells`` is a [T, 3]
    triangle array, a [T, k] polygon array (or a list or tuple of such rows), a
    (types, offsets, connectivity) triple or None (a point cloud, as ``[]``); a tuple
    of three is a triple only when it is a :class:`pystm.Cells` or three 1-D parts
    with ``len(types) == len(offsets) - 1``, so three triangles are three triangles
    (the rule: ``pystm._arrays.as_cells``).  ``num_vertices`` may be omitted: the
    first push gives it.
    Keyword arguments are the codec parameters (see :func:`parameters`; ``lambda_``
    for ``lambda``); unset ones keep libstm's defaults.

    Frames keep their precision: float64 frames are pushed as float64
    (``stm_encoder_push_frames_f64``: coded relative to an origin the encoder takes
    from the first frame, so a body far from the origin keeps its precision, and the
    file records float64 input, which :class:`pystm.Reader` reads back as float64);
    float32 frames (and any other dtype, converted once) as float32.

    When the stream is complete but misses a promise of the parameters (the KG,
    motion or STED target, the error bound), :meth:`finish` raises
    :class:`pystm.TargetMissedError` (the output is kept, complete and valid);
    with ``accept_miss=True`` (here, or given to :meth:`finish`) it issues a
    :class:`pystm.TargetMissedWarning` instead.  :attr:`stats` gives the figures.

    Point and cell arrays (format 1.3) are declared here: ``point_data`` and
    ``cell_data`` map names to :class:`pystm.ArraySpec` ``(dtype, components)`` for a
    time-varying array, whose values then come with every :meth:`push`, or to
    :func:`pystm.static` values ([N, C] or [N]), stored once.  ``bounds`` gives float
    arrays an error bound or an RMS target (see :func:`encode`; a relative one,
    ``("rel", x)`` or ``("rms_rel", x)``, is taken against the reference range given
    as its third item, else against the range of the first batch).  :attr:`array_stats` lists what was stored.

    Use as a context manager: leaving the block normally finishes the stream, leaving
    it through an exception abandons it (a partial file is removed)::

        with pystm.Encoder("out.stm", faces, omega=0.999) as enc:
            for batch in batches:
                enc.push(batch)

    A file-like output's ``write()`` is called from inside :meth:`push`,
    :meth:`finish` and the opening of the output.  It may read :attr:`bytes_written`,
    :attr:`frames_pushed` and :attr:`num_vertices` (to report progress); calling
    :meth:`push`, :meth:`finish` or :meth:`close` from there raises BadStateError
    and makes the running call fail too.  An exception raised by ``write()``
    (KeyboardInterrupt included) propagates from the running call, and the encoder
    is then failed: later pushes and finish raise BadStateError.  What ``write()``
    already accepted stays in the file-like object.
    """

    def __init__(self, output: Union[PathLike, BinaryIO], cells: CellsLike,
                 num_vertices: Optional[int] = None, *, point_data: ArraysLike = None,
                 cell_data: ArraysLike = None, bounds: BoundsLike = None,
                 accept_miss: bool = False, **params: Any) -> None:
        self._params = _resolve_params(params)
        self._decls: list[_Decl] = declare_stream(point_data, cell_data, bounds)
        self._array_stats: Optional[tuple[ArrayStats, ...]] = None
        self._accept_miss = bool(accept_miss)
        self._stats: Optional[ErrorStats] = None
        self._normal_error: Optional[NormalError] = None
        if isinstance(output, (str, bytes, os.PathLike)):
            self._path: Optional[str] = os.fsdecode(os.fspath(output))
            self._file: Optional[BinaryIO] = None
        elif callable(getattr(output, "write", None)):
            self._path = None
            self._file = output
        else:
            raise TypeError("output must be a path or a binary file-like object")
        self._cells = as_cells(cells, num_vertices)
        self._core: Optional[_core.Encoder] = None
        self._num_vertices: Optional[int] = None
        self._finished = False
        self._closed = False
        self._failed: Optional[str] = None
        self._memory = False
        if num_vertices is not None:
            self._start(int(num_vertices))

    @classmethod
    def _to_memory(cls, cells: CellsLike, num_vertices: int, accept_miss: bool = False,
                   decls: Optional[list[_Decl]] = None, **params: Any) -> "Encoder":
        enc = cls.__new__(cls)
        enc._params = _resolve_params(params)
        enc._decls = list(decls or [])
        enc._array_stats = None
        enc._accept_miss = bool(accept_miss)
        enc._stats = None
        enc._normal_error = None
        enc._path, enc._file = None, None
        enc._memory = True
        enc._cells = as_cells(cells, num_vertices)
        enc._core = None
        enc._num_vertices = None
        enc._finished = False
        enc._closed = False
        enc._failed = None
        enc._start(num_vertices)
        return enc

    def _start(self, num_vertices: int) -> None:
        if num_vertices < 1:
            raise InvalidArgumentError("num_vertices must be at least 1")
        cells = as_cells(self._cells, num_vertices)  # checks ids against V
        check_static(self._decls, num_vertices, len(cells.offsets) - 1)
        # Under a memory limit: OpenBLAS's buffers mapped first, fewer threads if need be.
        self._params = _blas.threads_for_encoder(self._params, _PARAMS["threads"].id)
        core = _core.Encoder()
        for pid, value in self._params:
            core.set_param(pid, value)
        tris = cells.as_triangles()
        if tris is not None:
            core.set_triangles(num_vertices, tris)
        else:
            core.set_mesh(num_vertices, cells.types, cells.offsets, cells.connectivity)
        for d in self._decls:
            d.index = core.add_array(d.name, _ASSOC[d.association], _DTYPE_IDS[d.dtype],
                                     d.components, int(_core.ARRAY_STATIC) if d.static else 0)
            if not d.bound.exact:
                core.set_array_bound(d.index, *d.bound)
            if not d.rms.none:
                core.set_array_target_rms(d.index, *d.rms)
        # Known before the output is opened: opening writes the header through a
        # file-like's write(), which may already query (or misuse) this encoder.
        self._core = core
        self._num_vertices = num_vertices
        try:
            if self._memory:
                core.open_memory()
            elif self._path is not None:
                core.open_file(self._path)
            else:
                core.open_writer(self._file)
        except BaseException as e:
            # Failed (stm.h: a failed open leaves the encoder failed).  Not retried
            # at the next push: a file-like output may already hold part of a header.
            # The released core keeps its counts for the queries.
            self._failed = f"opening the output failed: {type(e).__name__}: {e}"
            core.close()
            raise
        # Static arrays: once, before the first positions.
        try:
            for d in self._decls:
                if d.static:
                    assert d.values is not None
                    core.push_array(d.index, d.values, 1)
        except BaseException as e:
            self._failed = f"pushing a static array failed: {type(e).__name__}: {e}"
            raise

    @property
    def num_vertices(self) -> Optional[int]:
        """Vertices per frame (None until given or until the first push)."""
        return self._num_vertices

    @property
    def frames_pushed(self) -> int:
        """Frames pushed so far.  It never blocks: from inside the output's write()
        it is the frames taken so far (those of the batch being pushed included),
        and after :meth:`finish` or :meth:`close` the final count."""
        return 0 if self._core is None else self._core.frames_pushed()

    @property
    def bytes_written(self) -> int:
        """Bytes written to the output so far.  It never blocks: from inside the
        output's write() it is what the output accepted before that call, and after
        :meth:`finish` or :meth:`close` the final count."""
        return 0 if self._core is None else self._core.bytes_written()

    def push(self, frames: npt.ArrayLike, times: Optional[npt.ArrayLike] = None, *,
             point_data: ArraysLike = None, cell_data: ArraysLike = None) -> None:
        """Push one frame [V, 3] or a batch [n, V, 3]: float64 (or wider) frames as
        float64 (``stm_encoder_push_frames_f64``), any other dtype converted once to
        float32 (``stm_encoder_push_frames``); the two may be mixed.  ``times`` (optional, one per frame) must increase strictly over
        the whole sequence; without it frame f gets time f.  ``point_data`` and
        ``cell_data`` hold the values of every time-varying array declared to the
        Encoder for these frames, ``[n, N, C]`` or ``[n, N]`` (for one frame [V, 3],
        ``[N, C]`` or ``[N]`` too), in the declared dtype; they are pushed before the
        positions (``stm_encoder_push_array``).  NaN/Inf positions, a wrong shape or
        a missing, undeclared or mistyped array raise before anything is kept."""
        if self._finished:
            raise BadStateError("push: the encoder is finished or closed", 7)
        if self._failed:
            raise BadStateError(f"push: {self._failed}", 7)
        xyz = as_frames_keep(frames, "frames", allow_single=True,
                             num_vertices=self._num_vertices)
        t = as_times(times, xyz.shape[0])
        batch = batch_values(self._decls, point_data, cell_data, xyz.shape[0], xyz.shape[1],
                             len(self._cells.offsets) - 1, np.ndim(frames) == 2)
        if self._core is None:
            self._start(xyz.shape[1])
        self._push(xyz, t, batch)

    def _push(self, xyz: Union[npt.NDArray[np.float32], npt.NDArray[np.float64]],
              t: Optional[npt.NDArray[np.float64]],
              batch: Optional[list[tuple[_Decl, npt.NDArray[Any]]]] = None) -> None:
        assert self._core is not None
        n = xyz.shape[0]
        for i, (d, values) in enumerate(batch or []):
            try:
                self._core.push_array(d.index, values, n)
            except BaseException as e:
                if i:  # earlier arrays hold these frames, the positions do not
                    self._failed = (f"pushing {d.label} failed after other arrays of the "
                                    f"batch: {type(e).__name__}: {e}")
                raise
        if xyz.dtype == np.float64:
            self._core.push_f64(cast(npt.NDArray[np.float64], xyz), t)
        else:
            self._core.push(cast(npt.NDArray[np.float32], xyz), t)

    @property
    def stats(self) -> ErrorStats:
        """What the segments written so far achieved, combined (``stm_encoder_stats``):
        after :meth:`finish`, the whole stream's :class:`pystm.ErrorStats` (also
        after :meth:`close`).  BadStateError before the output is opened, or after a
        close that did not finish."""
        if self._stats is not None:
            return self._stats
        if self._core is None or self._closed:
            raise BadStateError("stats: the encoder has no output open and did not finish", 7)
        return ErrorStats._from_core(self._core.stats())

    @property
    def normal_error(self) -> NormalError:
        """The vertex-normal error of the segments written so far as the encoder
        measured it (``stm_encoder_normal_error``): mean over every segment, ``p95`` and
        ``max`` the largest segment's; measured only where a normal target applies
        (``target_normal`` / ``target_normal_p95`` or the visual default) and the mesh
        has faces, else ``counted`` is 0 and the angles NaN.  After :meth:`finish`,
        the whole stream's (also after :meth:`close`).  BadStateError as for
        :attr:`stats`."""
        if self._normal_error is not None:
            return self._normal_error
        if self._core is None or self._closed:
            raise BadStateError("normal_error: the encoder has no output open and did not "
                                "finish", 7)
        return _normal_from_core(self._core.normal_error())

    @property
    def array_stats(self) -> tuple[ArrayStats, ...]:
        """Every declared array with what is stored of it so far
        (``stm_encoder_array_stats``: bytes, bound, errors), in declaration order;
        after :meth:`finish`, the whole stream's (also after :meth:`close`)."""
        if self._array_stats is not None:
            return self._array_stats
        if self._core is None or self._closed:
            if not self._decls:
                return ()
            raise BadStateError("array_stats: the encoder has no output open and did not "
                                "finish", 7)
        return self._read_array_stats()

    def _read_array_stats(self) -> tuple[ArrayStats, ...]:
        assert self._core is not None
        return tuple(_stats_from(self._core.array_stats(d.index), d.name, d.association,
                                 d.dtype, d.components, d.static, d.bound, d.rms)
                     for d in self._decls)

    def finish(self, accept_miss: Optional[bool] = None) -> int:
        """Encode the buffered frames, write the index and close the output (renaming
        the temporary file to PATH).  Returns the total bytes written; :attr:`stats`
        then holds the stream's figures.

        If the complete stream misses a promise (``STM_WARNING_TARGET_MISSED``), raises
        :class:`pystm.TargetMissedError` carrying the stats (the output is kept,
        complete and valid), or, with ``accept_miss`` (default: the constructor's),
        issues a :class:`pystm.TargetMissedWarning` and returns normally."""
        if self._finished:
            raise BadStateError("finish: the encoder is already finished or closed", 7)
        if self._failed:
            raise BadStateError(f"finish: {self._failed}", 7)
        if self._core is None:
            raise BadStateError("finish: no frame was pushed", 7)
        n, status, detail = self._finish_core()
        if status == _core.STATUS_TARGET_MISSED:
            accept = self._accept_miss if accept_miss is None else bool(accept_miss)
            self._missed(detail, accept, None)
        return n

    def _finish_core(self) -> tuple[int, int, str]:
        """finish without judging a miss: (bytes written, status, detail)."""
        assert self._core is not None
        status, detail = self._core.finish()
        self._finished = True
        self._stats = ErrorStats._from_core(self._core.stats())
        self._normal_error = _normal_from_core(self._core.normal_error())
        self._array_stats = self._read_array_stats()
        n = self._core.bytes_written()
        if self._file is not None and callable(getattr(self._file, "flush", None)):
            self._file.flush()
        return n, status, detail

    def _missed(self, detail: str, accept: bool, data: Optional[bytes]) -> None:
        """Raise TargetMissedError, or warn when the miss is accepted."""
        where = (f"the file {self._path} is" if self._path is not None
                 else "the stream is")
        stats = self._stats
        summary = stats.describe() if stats is not None else ""
        message = (f"finish: {where} complete and valid, but misses a target "
                   f"({summary}): {detail}")
        missed_arrays = [a.describe() for a in (self._array_stats or ()) if a.missed]
        if missed_arrays:
            message += "; arrays that miss their bound: " + "; ".join(missed_arrays)
        if accept:
            warnings.warn(TargetMissedWarning(message, stats, detail), stacklevel=3)
            return
        raise TargetMissedError(
            message + "; pass accept_miss=True to accept such a stream",
            int(_core.STATUS_TARGET_MISSED), detail, stats, data, self._path)

    def _take_bytes(self) -> bytes:
        assert self._core is not None
        return self._core.take_bytes()

    def close(self) -> None:
        """Release the C encoder.  An unfinished stream is abandoned (a partial file
        is removed).  Closing twice is allowed; the queries keep their final counts.
        BadStateError from inside the output's write() (the encode then fails)."""
        if self._closed:
            return
        if self._core is not None:
            self._core.close()  # refused from inside write(): nothing changes then
        self._finished = True
        self._closed = True

    def abort(self) -> None:
        """Abandon the stream: same as :meth:`close` before :meth:`finish`."""
        self.close()

    def __enter__(self) -> "Encoder":
        return self

    def __exit__(self, exc_type: Optional[type[BaseException]],
                 exc: Optional[BaseException], tb: Optional[TracebackType]) -> None:
        try:
            if exc_type is None and not self._finished:
                self.finish()
        finally:
            self.close()


def _whole_animation(verts: npt.ArrayLike
                     ) -> Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]:
    xyz = as_frames_keep(verts)
    if xyz.shape[0] == 0 or xyz.shape[1] == 0:
        raise InvalidArgumentError(
            f"verts must hold at least one frame of one vertex, got shape {list(xyz.shape)}")
    return xyz


def _diagonal(xyz: Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]) -> float:
    """Bounding-box diagonal of every point of every frame: libstm's
    (stm_metric_bbox_diagonal) for float32, in double for float64."""
    if xyz.dtype == np.float64:
        pts = xyz.reshape(-1, 3)
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    return float(_core.bbox_diagonal(cast(npt.NDArray[np.float32], xyz)))


def _reference_extent(xyz: Union[npt.NDArray[np.float32], npt.NDArray[np.float64]],
                      params: dict[str, Any]) -> dict[str, Any]:
    """With the whole animation at hand, ``max_error_rel`` is taken relative to its
    bounding-box diagonal, declared to libstm as ``reference_extent`` (without it, the
    C library, which streams, uses the first frame's diagonal)."""
    rel = params.get("max_error_rel")
    if not rel or params.get("max_error") or params.get("reference_extent"):
        return params
    if isinstance(rel, bool) or not isinstance(rel, (int, float, np.number)):
        raise TypeError(f"parameter max_error_rel must be a number, not {type(rel).__name__}")
    if not 0 < rel <= 1:
        raise InvalidArgumentError(f"max_error_rel = {rel} is invalid: it must be in (0, 1]")
    diag = _diagonal(xyz)
    if not diag > 0:
        raise InvalidArgumentError("max_error_rel: every frame is one point, so the "
                                   "bound would be 0; give max_error instead")
    return dict(params, reference_extent=diag)


class Encoded(bytes):
    """The bytes of a ``.stm`` stream made by :func:`encode` (a ``bytes``
    subclass), with what the encoder achieved in :attr:`stats` and
    :attr:`normal_error` and, for every array it stored, in :attr:`arrays`."""

    #: The stream's :class:`pystm.ErrorStats` (``stm_encoder_stats`` after finish).
    stats: ErrorStats
    #: Every array stored, in declaration order (:class:`pystm.ArrayStats`: bytes,
    #: bound, errors; ``stm_encoder_array_stats``); empty without arrays.
    arrays: tuple[ArrayStats, ...]
    #: The vertex-normal error the encoder measured (:attr:`Encoder.normal_error`);
    #: None when not given.
    normal_error: Optional[NormalError]

    def __new__(cls, data: bytes, stats: ErrorStats,
                arrays: tuple[ArrayStats, ...] = (),
                normal_error: Optional[NormalError] = None) -> "Encoded":
        self = super().__new__(cls, data)
        self.stats = stats
        self.arrays = tuple(arrays)
        self.normal_error = normal_error
        return self

    def __reduce__(self) -> tuple[type["Encoded"],
                                  tuple[bytes, ErrorStats, tuple[ArrayStats, ...],
                                        Optional[NormalError]]]:
        """Pickled with its stats (bytes' own reduction would drop them)."""
        return (Encoded, (bytes(self), self.stats, self.arrays, self.normal_error))


def _normal_from_core(t: tuple[float, float, float, int, int, int]) -> NormalError:
    mean, p95, top, counted, degenerate, faceless = t
    return NormalError(float(mean), float(p95), float(top), int(counted), int(degenerate),
                       int(faceless))


def _arrays_of(xyz: Union[npt.NDArray[np.float32], npt.NDArray[np.float64]],
               cells: CellsLike, point_data: ArraysLike, cell_data: ArraysLike,
               bounds: BoundsLike) -> list[_Decl]:
    if point_data is None and cell_data is None:
        if bounds:
            raise InvalidArgumentError("bounds given without point_data or cell_data")
        return []
    num_cells = len(as_cells(cells, xyz.shape[1]).offsets) - 1
    return declare_full(point_data, cell_data, bounds, xyz.shape[0], xyz.shape[1],
                        num_cells)


def encode(verts: npt.ArrayLike, cells: CellsLike, times: Optional[npt.ArrayLike] = None,
           *, point_data: ArraysLike = None, cell_data: ArraysLike = None,
           bounds: BoundsLike = None, accept_miss: bool = False,
           **params: Any) -> Encoded:
    """Compress an animation to the bytes of a ``.stm`` stream.

    ``verts`` is [F, V, 3]: float64 (or wider) stays float64 (pushed with
    ``stm_encoder_push_frames_f64``, read back as float64), any other float dtype is
    converted once to float32 C order;
    ``cells`` a [T, 3] triangle array, a [T, k] polygon array (or a list or tuple of
    such rows), a (types, offsets, connectivity) VTK triple (see :class:`pystm.Cells`;
    a plain tuple of three is one only with 1-D parts and ``len(types) ==
    len(offsets) - 1``) or None (as ``[]`` or ``np.zeros((0, 3))``: a point cloud);
    ``times`` optional, F strictly increasing values.  Keyword arguments are the codec
    parameters, defaulting to libstm's (see :func:`pystm.parameters`); ``codec`` and
    ``mode`` also take the names ``"trajectory"``/``"paper"``/``"quantized"``
    (``"libstm"`` is the trajectory codec's former name) and
    ``"long"``/``"adaptive"``/``"fixed"``.  By default the trajectory codec meets KG
    0.5 % and a motion error of 5 % (``target_motion``); ``target_kg``,
    ``target_sted``, ``step`` or ``max_error``/``max_error_rel``
    (every coordinate within the bound; relative to the animation's bounding-box
    diagonal, which is recorded as ``reference_extent``) choose otherwise.

    ``point_data`` and ``cell_data`` (format 1.3) map names to arrays: time-varying
    ``[F, N, C]`` or ``[F, N]`` (N the vertex count, or the cell count for cell
    data; 1..9 components), or static, wrapped as ``pystm.static(values)``
    (``[N, C]`` or ``[N]``).  Their dtype is kept (int8..int64, uint8..uint64,
    float32, float64; any other is TypeError naming the array).  Every array is
    stored exactly unless ``bounds`` gives a float array a bound: ``{name: x}`` (every
    value within x), ``{name: ("rel", x)}`` (within x times the array's range over
    the whole series, declared as its reference range) or ``("rel", x, range)``, or
    a target RMS error on every segment: ``("rms", x)``, ``("rms_rel", x)`` (x times
    that range) or ``("rms_rel", x, range)``, or a list of one bound and one target
    (both hold); a key may be ``("point", name)`` or ``("cell", name)`` where both
    have the name.

    Returns the bytes as :class:`pystm.Encoded`, whose ``.stats`` is what the
    encoder achieved (:class:`pystm.ErrorStats`) and ``.arrays`` every array
    stored with its bytes, bound and errors (:class:`pystm.ArrayStats`).  A complete stream that misses a
    promise raises :class:`pystm.TargetMissedError` (its ``.data`` holds the bytes,
    ``.stats`` the figures), or with ``accept_miss=True`` issues a
    :class:`pystm.TargetMissedWarning` and returns the bytes.
    """
    xyz = _whole_animation(verts)
    t = as_times(times, xyz.shape[0])
    decls = _arrays_of(xyz, cells, point_data, cell_data, bounds)
    params = _reference_extent(xyz, params)
    enc = Encoder._to_memory(cells, xyz.shape[1], decls=decls, **params)
    try:
        enc._push(xyz, t, [(d, d.values) for d in decls if not d.static
                           and d.values is not None])
        _, status, detail = enc._finish_core()
        data = enc._take_bytes()
        stats = enc.stats
        if status == _core.STATUS_TARGET_MISSED:
            enc._missed(detail, bool(accept_miss), data)
        return Encoded(data, stats, enc.array_stats, enc.normal_error)
    finally:
        enc.close()


def encode_file(path: PathLike, verts: npt.ArrayLike, cells: CellsLike,
                times: Optional[npt.ArrayLike] = None, *, point_data: ArraysLike = None,
                cell_data: ArraysLike = None, bounds: BoundsLike = None,
                accept_miss: bool = False, **params: Any) -> int:
    """Compress an animation into the file ``path`` (as :func:`encode`); returns the
    bytes written.  The file appears only when complete (its temporary
    PATH.XXXXXXXX.partial is renamed).  A complete file that misses a promise raises
    :class:`pystm.TargetMissedError` (the file stays, complete and valid; ``.stats``
    says what was missed), or with ``accept_miss=True`` warns
    (:class:`pystm.TargetMissedWarning`).  ``pystm.open(path).stats`` reads the
    figures back from the file, ``pystm.open(path).array_stats`` those of every
    array stored (``point_data``, ``cell_data`` and ``bounds`` as for :func:`encode`)."""
    xyz = _whole_animation(verts)
    t = as_times(times, xyz.shape[0])
    decls = _arrays_of(xyz, cells, point_data, cell_data, bounds)
    params = _reference_extent(xyz, params)
    enc = Encoder(path, cells, None, accept_miss=accept_miss, **params)
    enc._decls = decls  # checked with the values at hand, declared when opened
    with enc:
        enc._start(xyz.shape[1])
        enc._push(xyz, t, [(d, d.values) for d in decls if not d.static
                           and d.values is not None])
        return enc.finish()


_DOC_PARAMS = "\n\n    Codec parameters (libstm defaults):\n\n" + _param_doc()
encode.__doc__ = (encode.__doc__ or "") + _DOC_PARAMS
encode_file.__doc__ = (encode_file.__doc__ or "") + _DOC_PARAMS
Encoder.__doc__ = (Encoder.__doc__ or "") + _DOC_PARAMS
