"""pystm - compression of deforming mesh animations (Python bindings of libstm).

A deforming mesh animation is a fixed set of cells over V vertices whose positions
change in each of F frames, held as a float32 or float64 [F, V, 3] array (float64
stays float64, in and out).  pystm stores it in a
compact ``.stm`` stream with controlled error and reads any frame back at once::

    import pystm
    anim = pystm.formats.load("horse.obj", "horse.pc2")
    data = pystm.encode(anim.verts, anim.faces, omega=0.999)
    reader = pystm.open(data)
    frame10 = reader[10]                                  # float32 [V, 3]
    print(pystm.metrics.kg_error(anim.verts, reader[:]))  # percent
    print(data.stats.kg_percent, data.stats.motion_percent)  # what the encoder met

Main names: :func:`encode`, :func:`encode_file`, :class:`Encoder` (streaming),
:func:`open` / :class:`Reader` (random access), :mod:`pystm.metrics`,
:mod:`pystm.formats`, :func:`parameters`, :class:`ErrorStats`, point and cell
arrays (``encode(..., point_data=..., cell_data=..., bounds=...)``,
:func:`static`, :class:`ArraySpec`, ``Reader.point_data``, :class:`ArrayStats`),
:func:`read_pvd` (a ``.pvd`` series of ``.vtu`` files, read with meshio) and
``Reader.to_vtk`` / ``Reader.to_pyvista`` (a frame for VTK or PyVista), and the
:class:`STMError` hierarchy (a complete stream that misses a target raises
:class:`TargetMissedError` unless ``accept_miss=True``).
C work runs with the GIL released.
"""

from __future__ import annotations

from . import _blas  # first: loads _core, single-threaded OpenBLAS under a memory limit
from . import _core
from ._arrays import Cells, CellsLike
from ._encode import Encoded, Encoder, ParamInfo, encode, encode_file, parameters
from ._errors import (
    BadStateError,
    CorruptDataError,
    FormatError,
    InvalidArgumentError,
    MismatchError,
    NumericError,
    OutOfMemoryError,
    STMError,
    STMIOError,
    TargetMissedError,
    TargetMissedWarning,
    TruncatedError,
    UnsupportedError,
)
from ._fields import (ArrayBound, ArrayMap, ArrayReader, ArrayRmsTarget, ArraySpec,
                      ArrayStats, Static, static)
from ._reader import Group, Reader, Segment, open
from ._series import PvdSeries, read_pvd
from ._stats import ErrorStats
from . import formats, metrics

#: Version of the linked libstm ("MAJOR.MINOR.PATCH"), which is also the package's.
__version__: str = _core.version_string()

#: The ``.stm`` format version this library writes, (major, minor).
FORMAT_VERSION: tuple[int, int] = (_core.FORMAT_VERSION_MAJOR, _core.FORMAT_VERSION_MINOR)

__all__ = [
    "__version__",
    "FORMAT_VERSION",
    "Cells",
    "CellsLike",
    "Encoder",
    "Encoded",
    "ErrorStats",
    "ParamInfo",
    "encode",
    "encode_file",
    "parameters",
    "Reader",
    "Segment",
    "Group",
    "open",
    "static",
    "Static",
    "ArraySpec",
    "ArrayStats",
    "ArrayBound",
    "ArrayRmsTarget",
    "ArrayReader",
    "ArrayMap",
    "read_pvd",
    "PvdSeries",
    "formats",
    "metrics",
    "STMError",
    "InvalidArgumentError",
    "OutOfMemoryError",
    "STMIOError",
    "CorruptDataError",
    "TruncatedError",
    "UnsupportedError",
    "BadStateError",
    "NumericError",
    "FormatError",
    "MismatchError",
    "TargetMissedError",
    "TargetMissedWarning",
]
