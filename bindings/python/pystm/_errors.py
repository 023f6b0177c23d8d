"""The exceptions of pystm: one hierarchy under :class:`STMError`.

Every failure reported by libstm (an ``stm_status``) or by the exchange-format
helpers (an ``stm_aio_status``) becomes an instance of one of these classes, carrying
the C status number in ``.status`` and the C detail message in ``.detail``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Optional

if TYPE_CHECKING:
    from ._stats import ErrorStats

__all__ = [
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


class STMError(Exception):
    """Base class of every error raised by libstm through pystm.

    Attributes:
        status: the C status code (``stm_status`` of stm.h, or ``stm_aio_status`` of
            anim_io/anim_io.h for :mod:`pystm.formats`); 0 for errors found in Python
            before calling C.
        detail: the C library's detail message ("" if none).
    """

    status: int
    detail: str

    def __init__(self, message: str, status: int = 0, detail: str = "") -> None:
        super().__init__(message)
        self.status = status
        self.detail = detail


class InvalidArgumentError(STMError, ValueError):
    """An argument is invalid: wrong shape, NaN/Inf, out-of-range value or cell index."""


class OutOfMemoryError(STMError, MemoryError):
    """An allocation failed inside libstm."""


class STMIOError(STMError, OSError):
    """Reading or writing failed: cannot open a file, short write, write callback error."""


class CorruptDataError(STMError):
    """The data is not a valid ``.stm`` stream (bad magic, failed CRC, absurd sizes)."""


class TruncatedError(STMError):
    """The stream ends before the requested data (a file cut short)."""


class UnsupportedError(STMError):
    """Valid data or a parameter value this libstm version cannot handle."""


class BadStateError(STMError):
    """A call made in the wrong order (e.g. pushing to a finished or closed encoder)."""


class NumericError(STMError):
    """LAPACK reported a failure."""


class FormatError(STMError, ValueError):
    """A PC2, MDD or OBJ file is malformed (pystm.formats)."""


class MismatchError(FormatError):
    """The frames of an OBJ sequence disagree in vertex count or faces."""


class TargetMissedError(STMError):
    """The encode finished and the stream is **complete and valid**, but at least one
    segment misses a promise of the parameters (``STM_WARNING_TARGET_MISSED``, status
    9): the KG target, the motion target, the error bound or the STED target.

    Raised by :meth:`pystm.Encoder.finish`, :func:`pystm.encode` and
    :func:`pystm.encode_file` unless they are given ``accept_miss=True`` (then a
    :class:`TargetMissedWarning` is issued instead).  The output is kept: a path
    output is in place at ``path``, :func:`pystm.encode`'s bytes are in ``data``,
    a file-like output holds the whole stream.

    Attributes:
        stats: the encoder's :class:`pystm.ErrorStats` (``stats.missed`` names what
            was missed), or None when not known.
        data: the complete stream's bytes (:func:`pystm.encode`), else None.
        path: the complete file (a path output), else None.
    """

    stats: Optional["ErrorStats"]
    data: Optional[bytes]
    path: Optional[str]

    def __init__(self, message: str, status: int = 9, detail: str = "",
                 stats: Optional["ErrorStats"] = None, data: Optional[bytes] = None,
                 path: Optional[str] = None) -> None:
        super().__init__(message, status, detail)
        self.stats = stats
        self.data = data
        self.path = path


class TargetMissedWarning(UserWarning):
    """Issued instead of :class:`TargetMissedError` when the caller passed
    ``accept_miss=True``: the stream is complete and valid but misses a promise.

    Attributes:
        stats: the encoder's :class:`pystm.ErrorStats`, or None.
        detail: libstm's detail message.
    """

    stats: Optional["ErrorStats"]
    detail: str

    def __init__(self, message: str, stats: Optional["ErrorStats"] = None,
                 detail: str = "") -> None:
        super().__init__(message)
        self.stats = stats
        self.detail = detail


# stm_status numbers (stm.h); numbered explicitly there, never reused.
_STATUS_CLASSES: dict[int, type[STMError]] = {
    1: InvalidArgumentError,
    2: OutOfMemoryError,
    3: STMIOError,
    4: CorruptDataError,
    5: TruncatedError,
    6: UnsupportedError,
    7: BadStateError,
    8: NumericError,
    9: TargetMissedError,  # STM_WARNING_TARGET_MISSED (pystm adds the stats itself)
}

# stm_aio_status numbers (anim_io/anim_io.h).
_AIO_STATUS_CLASSES: dict[int, type[STMError]] = {
    1: InvalidArgumentError,
    2: OutOfMemoryError,
    3: STMIOError,
    4: FormatError,
    5: MismatchError,
    6: UnsupportedError,
}


def _from_status(status: int, context: str, detail: str) -> STMError:
    """Build the exception for an stm_status (called by the C extension)."""
    from . import _core

    cls = _STATUS_CLASSES.get(status, STMError)
    message = f"{context}: {_core.status_string(status)}"
    if detail:
        message += f": {detail}"
    return cls(message, status, detail)


def _from_aio_status(status: int, context: str, detail: str) -> STMError:
    """Build the exception for an stm_aio_status (called by the C extension)."""
    from . import _core

    cls = _AIO_STATUS_CLASSES.get(status, STMError)
    message = detail if detail else f"{context}: {_core.aio_status_string(status)}"
    return cls(message, status, detail)
