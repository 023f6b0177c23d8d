"""Point and cell arrays (format 1.3, issue 15): declaring them for the encoder,
checking their values, and reading them back lazily (:class:`ArrayReader`).

The rule for static and time-varying arrays, without guessing: an array given as
it is is time-varying, ``[F, N, C]`` or ``[F, N]`` (one component); a static array
(one set of values for the whole file) is wrapped, ``pystm.static(values)`` with
``values`` ``[N, C]`` or ``[N]``.  N is the vertex count for point data and the cell
count for cell data.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import (TYPE_CHECKING, Any, Iterable, Iterator, Mapping, NamedTuple, Optional,
                    SupportsIndex, Union, cast)

import numpy as np
import numpy.typing as npt

from . import _core
from ._errors import InvalidArgumentError

if TYPE_CHECKING:
    from ._reader import Reader

__all__ = ["static", "Static", "ArraySpec", "ArrayStats", "ArrayBound", "ArrayRmsTarget",
           "ArrayReader",
           "ArrayMap", "ArraysLike", "BoundsLike", "DTYPES"]

#: The stm_dtype numbers of stm.h by numpy dtype (native byte order).
DTYPES: dict[np.dtype[Any], int] = {
    np.dtype(np.int8): 1, np.dtype(np.uint8): 2, np.dtype(np.int16): 3,
    np.dtype(np.uint16): 4, np.dtype(np.int32): 5, np.dtype(np.uint32): 6,
    np.dtype(np.int64): 7, np.dtype(np.uint64): 8, np.dtype(np.float32): 9,
    np.dtype(np.float64): 10,
}
_NUMPY_OF: dict[int, np.dtype[Any]] = {v: k for k, v in DTYPES.items()}

#: Association names, as the C enum stm_association numbers them.
_ASSOC = {"point": int(_core.POINT_DATA), "cell": int(_core.CELL_DATA)}
_ASSOC_NAME = {v: k for k, v in _ASSOC.items()}

MAX_COMPONENTS = int(_core.ARRAY_MAX_COMPONENTS)
MAX_NAME = int(_core.ARRAY_MAX_NAME)


class Static:
    """A static array: one set of values, ``[N, C]`` or ``[N]``, for every frame of
    the file (made by :func:`static`)."""

    __slots__ = ("values",)

    def __init__(self, values: npt.ArrayLike) -> None:
        if isinstance(values, (Static, ArraySpec)):
            raise TypeError("pystm.static() takes the values of an array")
        self.values = values

    def __repr__(self) -> str:
        shape = getattr(self.values, "shape", None)
        return f"pystm.static({'array of shape ' + str(list(shape)) if shape else '...'})"


def static(values: npt.ArrayLike) -> Static:
    """Mark an array as static: ``values`` ([N, C], or [N] for one component) is
    stored once and read back at every frame.  Without it, an array is
    time-varying ([F, N, C] or [F, N])."""
    return Static(values)


class ArraySpec(NamedTuple):
    """The declaration of a time-varying array for the streaming
    :class:`pystm.Encoder`, whose values come with each :meth:`~pystm.Encoder.push`:
    its numpy dtype (one of int8..uint64, float32, float64) and its number of
    components (1..9)."""

    dtype: npt.DTypeLike
    components: int = 1


class ArrayBound(NamedTuple):
    """The bound an array was declared with (``stm_encoder_set_array_bound``): an
    absolute ``max_error``, or ``max_error_rel`` times ``reference_range`` (0: the
    range of the first batch); all 0 for exact storage."""

    max_error: float
    max_error_rel: float
    reference_range: float

    @property
    def exact(self) -> bool:
        """True when no bound was declared (the array is stored exactly)."""
        return self.max_error == 0 and self.max_error_rel == 0


class ArrayRmsTarget(NamedTuple):
    """The RMS target an array was declared with
    (``stm_encoder_set_array_target_rms``): an absolute ``rms_error``, or
    ``rms_error_rel`` times ``reference_range`` (0: the range of the first batch); all
    0 for none.  It holds on every segment, so on the whole file.  Files do not record
    it (they record the bound each segment was coded with and the errors measured):
    only the encoder's :class:`ArrayStats` carry it."""

    rms_error: float
    rms_error_rel: float
    reference_range: float

    @property
    def none(self) -> bool:
        """True when no RMS target was declared."""
        return self.rms_error == 0 and self.rms_error_rel == 0


_NO_RMS = ArrayRmsTarget(0.0, 0.0, 0.0)


#: What ``point_data`` and ``cell_data`` take: a mapping (or a sequence of pairs)
#: from names to arrays (time-varying), :func:`static` arrays, or, for the streaming
#: :class:`pystm.Encoder`, :class:`ArraySpec` declarations.
ArraysLike = Union[Mapping[str, Any], Iterable[tuple[str, Any]], None]

#: What ``bounds`` takes: a mapping from array names (or ``("point", name)`` /
#: ``("cell", name)`` pairs) to a bound: a number (absolute), ``("abs", x)``,
#: ``("rel", x)`` (relative to the array's range) or ``("rel", x, range)``; or to a
#: target RMS error: ``("rms", x)`` (absolute), ``("rms_rel", x)`` or
#: ``("rms_rel", x, range)``; or to a list of one bound and one RMS target (both
#: hold), such as ``[("rel", 1e-3), ("rms_rel", 1e-4)]``.
BoundsLike = Optional[Mapping[Union[str, tuple[str, str]], Any]]


@dataclass(frozen=True)
class ArrayStats:
    """What is stored of one array and how well (``stm_array_stats``), measured by
    the encoder on what it wrote.

    Attributes:
        name, association: the array's name and ``"point"`` or ``"cell"``.
        dtype: its numpy dtype name (``"float64"``, ``"int32"``, ...).
        components: components per tuple (1..9).
        static: True for a static array (stored once).
        bytes: bytes of its coded values in the stream.
        num_values: values stored (frames x tuples x components; static ones once).
        bound: the absolute bound the values were coded with (0: stored exactly).
        max_error, rms_error: the largest and the RMS absolute error of a decoded
            value (0 for exact storage).
        exact_values: values stored exactly because the bound could not hold them
            in the dtype, or they are not finite.
        missed: True if a value misses the bound, or a segment's RMS error the RMS
            target (never expected).
        declared: the bound as declared (:class:`ArrayBound`).
        rms_target: the RMS target as declared (:class:`ArrayRmsTarget`; the
            encoder's stats only: a file does not record it, and a Reader's stats
            hold zeros).
    """

    name: str
    association: str
    dtype: str
    components: int
    static: bool
    bytes: int
    num_values: int
    bound: float
    max_error: float
    rms_error: float
    exact_values: int
    missed: bool
    declared: ArrayBound
    rms_target: ArrayRmsTarget = _NO_RMS

    @property
    def exact(self) -> bool:
        """True when the array is stored exactly (no bound)."""
        return self.bound == 0

    @property
    def bits_per_value(self) -> float:
        """Bits of the stream per stored value (NaN when nothing is stored)."""
        return 8.0 * self.bytes / self.num_values if self.num_values else math.nan

    def describe(self) -> str:
        """One line: name, kind, bytes, bound and the errors measured."""
        kind = "static" if self.static else "time-varying"
        comps = f"x{self.components}" if self.components > 1 else ""
        text = (f"{self.association} array {self.name} ({self.dtype}{comps}, {kind}): "
                f"{self.bytes} bytes, {self.bits_per_value:.3g} bits/value, ")
        if self.exact:
            text += "exact"
        else:
            d = self.declared
            if d.exact:
                how = "chosen for an RMS target"
            elif d.max_error == 0:
                how = f"relative {d.max_error_rel:g} of range {d.reference_range:g}"
            else:
                how = "absolute"
            text += (f"bound {self.bound:.4g} ({how}), max error {self.max_error:.4g}, "
                     f"rms {self.rms_error:.4g}")
            t = self.rms_target
            if not t.none:
                text += (f" (target {t.rms_error:g})" if t.rms_error else
                         f" (target {t.rms_error_rel:g} of range "
                         f"{t.reference_range or 'of the first batch'})")
            if self.exact_values:
                text += f", {self.exact_values} values exact"
        if self.missed:
            text += ", MISSED its bound or RMS target"
        return text


def _stats_from(row: tuple[int, int, float, float, float, int, int], name: str,
                association: str, dtype: np.dtype[Any], components: int, is_static: bool,
                declared: ArrayBound, rms_target: ArrayRmsTarget = _NO_RMS) -> ArrayStats:
    nbytes, nvalues, bound, mx, rms, exact, missed = row
    return ArrayStats(name, association, dtype.name, int(components), bool(is_static),
                      int(nbytes), int(nvalues), float(bound), float(mx), float(rms),
                      int(exact), bool(missed), declared, rms_target)


# -- declaring and checking ---------------------------------------------------------

@dataclass
class _Decl:
    """One array to declare: what add_array and set_array_bound take, and for
    pystm.encode or a static array its values, checked and C-ordered."""

    name: str
    association: str
    dtype: np.dtype[Any]
    components: int
    static: bool
    values: Optional[npt.NDArray[Any]] = None  # [F or 1, N, C]
    bound: ArrayBound = ArrayBound(0.0, 0.0, 0.0)
    rms: ArrayRmsTarget = _NO_RMS
    index: int = -1

    @property
    def label(self) -> str:
        return f"{self.association}_data[{self.name!r}]"


def _items(arrays: ArraysLike, what: str) -> list[tuple[str, Any]]:
    if arrays is None:
        return []
    if isinstance(arrays, Mapping):
        pairs = list(arrays.items())
    else:
        try:
            pairs = [cast(tuple[str, Any], tuple(p)) for p in arrays]
        except TypeError:
            raise TypeError(f"{what} must be a mapping from names to arrays, or a "
                            f"sequence of (name, array) pairs") from None
        if any(len(p) != 2 for p in pairs):
            raise TypeError(f"{what} must be a mapping from names to arrays, or a "
                            f"sequence of (name, array) pairs")
    seen: set[str] = set()
    for name, _ in pairs:
        if not isinstance(name, str):
            raise TypeError(f"{what}: array names must be str, not {type(name).__name__} "
                            f"({name!r})")
        raw = name.encode("utf-8", "surrogatepass")
        if not raw or len(raw) > MAX_NAME or b"\0" in raw:
            raise InvalidArgumentError(
                f"{what}[{name!r}]: an array name must be 1 to {MAX_NAME} bytes of UTF-8 "
                f"without a zero byte")
        if name in seen:
            raise InvalidArgumentError(f"{what}: the array name {name!r} is given twice")
        seen.add(name)
    return cast(list[tuple[str, Any]], pairs)


def _dtype_of(values: Any, label: str) -> np.dtype[Any]:
    dt = np.dtype(values.dtype) if hasattr(values, "dtype") else None
    if dt is None:
        raise TypeError(f"{label}: not an array")
    native = dt.newbyteorder("=") if dt.byteorder not in ("=", "|") else dt
    if native not in DTYPES:
        hint = ""
        if dt.kind == "b":
            hint = " (store a mask as uint8: a.astype(np.uint8))"
        elif dt.kind == "f":
            hint = " (convert it to float32 or float64)"
        elif dt.kind in "USO":
            hint = " (strings and objects cannot be stored)"
        raise TypeError(f"{label}: dtype {dt} cannot be stored; an array holds int8..int64, "
                        f"uint8..uint64, float32 or float64 values{hint}")
    return cast("np.dtype[Any]", native)


def _as_values(values: Any, label: str, dtype: Optional[np.dtype[Any]] = None
               ) -> npt.NDArray[Any]:
    if isinstance(values, ArraySpec):
        raise TypeError(f"{label}: an ArraySpec declares an array for the streaming "
                        f"Encoder; pystm.encode takes the values themselves")
    try:
        arr = np.asarray(values)
    except (ValueError, TypeError) as e:
        raise InvalidArgumentError(f"{label}: not an array of numbers ({e})") from None
    got = _dtype_of(arr, label)
    if dtype is not None and got != dtype:
        raise TypeError(f"{label}: holds {got} values but is declared {dtype}")
    return np.ascontiguousarray(arr, dtype=got)


def _components(c: int, label: str) -> int:
    if not 1 <= c <= MAX_COMPONENTS:
        raise InvalidArgumentError(
            f"{label}: {c} components; an array has 1 to {MAX_COMPONENTS}")
    return c


def _static_values(values: Any, label: str, tuples: int) -> tuple[npt.NDArray[Any], int]:
    """[N, C] or [N] -> ([1, N, C], C)."""
    arr = _as_values(values, label)
    if arr.ndim == 1:
        arr = arr.reshape(arr.shape[0], 1)
    if arr.ndim != 2 or arr.shape[0] != tuples:
        raise InvalidArgumentError(
            f"{label}: a static array must have shape [{tuples}, C] or [{tuples}] "
            f"(one tuple per {'vertex' if 'point' in label else 'cell'}), got "
            f"{list(np.shape(values))}")
    c = _components(arr.shape[1], label)
    return arr.reshape(1, tuples, c), c


def _varying_values(values: Any, label: str, frames: int, tuples: int,
                    dtype: Optional[np.dtype[Any]] = None,
                    components: Optional[int] = None, single: bool = False
                    ) -> npt.NDArray[Any]:
    """[F, N, C] or [F, N] (or, for one frame pushed alone, [N, C] or [N]) ->
    [F, N, C], checked against the frames and the tuples."""
    arr = _as_values(values, label, dtype)
    shape = list(arr.shape)
    per = "vertex" if label.startswith("point") else "cell"
    if single and arr.ndim in (1, 2) and shape[0] == tuples:
        arr = arr.reshape((1,) + arr.shape)
        if arr.ndim == 2:
            arr = arr.reshape(arr.shape + (1,))
    if arr.ndim == 2:
        if shape == [frames, tuples]:
            arr = arr.reshape(frames, tuples, 1)
        else:
            hint = ""
            if shape[0] == tuples and 1 <= shape[1] <= MAX_COMPONENTS:
                hint = ("; for a static array (the same values at every frame) pass "
                        "pystm.static(values)")
            raise InvalidArgumentError(
                f"{label}: a time-varying array must have shape [{frames}, {tuples}, C] or "
                f"[{frames}, {tuples}] ({frames} frames, one tuple per {per}), got "
                f"{shape}{hint}")
    if arr.ndim != 3 or arr.shape[0] != frames or arr.shape[1] != tuples:
        raise InvalidArgumentError(
            f"{label}: a time-varying array must have shape [{frames}, {tuples}, C] or "
            f"[{frames}, {tuples}] ({frames} frames, one tuple per {per}), got {shape}")
    c = _components(arr.shape[2], label)
    if components is not None and c != components:
        raise InvalidArgumentError(
            f"{label}: {c} components, declared {components}")
    return arr


def _parse_bound(spec: Any, label: str) -> tuple[str, float, Optional[float]]:
    """A bound or an RMS target as ("abs" | "rel" | "rms" | "rms_rel", x, reference
    range or None)."""
    def number(x: Any) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
            raise TypeError(f"bounds for {label}: expected a number, not {x!r}")
        v = float(x)
        if not math.isfinite(v) or v < 0:
            raise InvalidArgumentError(
                f"bounds for {label}: {v!r} is not a finite, non-negative number")
        return v

    if isinstance(spec, tuple) and spec and isinstance(spec[0], str):
        kind = spec[0]
        if kind in ("abs", "rms") and len(spec) == 2:
            return kind, number(spec[1]), None
        if kind in ("rel", "rms_rel") and len(spec) in (2, 3):
            rng = number(spec[2]) if len(spec) == 3 else None
            x = number(spec[1])
            if x > 1:
                raise InvalidArgumentError(
                    f"bounds for {label}: a relative bound is a fraction of the range, "
                    f"at most 1, not {x!r}")
            return kind, x, rng
        raise InvalidArgumentError(
            f"bounds for {label}: {spec!r}; expected a number (absolute), ('abs', x), "
            f"('rel', x), ('rel', x, reference_range), an RMS target ('rms', x), "
            f"('rms_rel', x) or ('rms_rel', x, reference_range), or a list of one bound "
            f"and one RMS target")
    return "abs", number(spec), None


def _value_range(values: npt.NDArray[Any]) -> float:
    """Largest minus smallest finite value, over every component and frame."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return 0.0
    return float(np.float64(finite.max()) - np.float64(finite.min()))


def _apply_bounds(decls: list[_Decl], bounds: BoundsLike) -> None:
    """Attach the bounds to the declarations (a relative bound without a range gets
    the range of the values at hand, when they are: pystm.encode's whole series)."""
    if not bounds:
        return
    if not isinstance(bounds, Mapping):
        raise TypeError("bounds must be a mapping from array names to bounds")
    for key, spec in bounds.items():
        if isinstance(key, tuple) and len(key) == 2 and key[0] in _ASSOC:
            found = [d for d in decls if (d.association, d.name) == key]
            what = f"{key[0]}_data[{key[1]!r}]"
        elif isinstance(key, str):
            found = [d for d in decls if d.name == key]
            what = repr(key)
            if len(found) > 1:
                raise InvalidArgumentError(
                    f"bounds[{key!r}]: both point_data and cell_data have an array "
                    f"{key!r}; use the key ('point', {key!r}) or ('cell', {key!r})")
        else:
            raise TypeError(f"bounds: a key is an array name or a ('point' | 'cell', name) "
                            f"pair, not {key!r}")
        if not found:
            raise InvalidArgumentError(
                f"bounds names {what}, which is not among the arrays "
                f"({', '.join(d.label for d in decls) or 'none'})")
        d = found[0]
        if d.dtype.kind != "f":
            raise InvalidArgumentError(
                f"bounds for {d.label}: an {d.dtype} array is always stored exactly; "
                f"only float arrays take a bound")
        combined = isinstance(spec, list) or (
            isinstance(spec, tuple) and bool(spec) and
            all(isinstance(item, (tuple, list)) for item in spec))
        parsed = [_parse_bound(tuple(item) if isinstance(item, list) else item, d.label)
                  for item in (spec if combined else [spec])]
        rms = [p for p in parsed if p[0].startswith("rms")]
        if not parsed or len(rms) > 1 or len(parsed) - len(rms) > 1:
            raise InvalidArgumentError(
                f"bounds for {d.label}: {spec!r}; a list holds one bound and one RMS "
                f"target, such as [('rel', 1e-3), ('rms_rel', 1e-4)]")
        for kind, x, rng in parsed:
            if kind in ("rel", "rms_rel") and rng is None:
                rng = _value_range(d.values) if d.values is not None else 0.0
            if kind == "abs":
                d.bound = ArrayBound(x, 0.0, 0.0)
            elif kind == "rel":
                d.bound = ArrayBound(0.0, x, float(rng or 0.0))
            elif kind == "rms":
                d.rms = ArrayRmsTarget(x, 0.0, 0.0)
            else:
                d.rms = ArrayRmsTarget(0.0, x, float(rng or 0.0))


def declare_full(point_data: ArraysLike, cell_data: ArraysLike, bounds: BoundsLike,
                 num_frames: int, num_vertices: int, num_cells: int) -> list[_Decl]:
    """The arrays of pystm.encode: every value at hand, checked."""
    decls: list[_Decl] = []
    for assoc, arrays, tuples in (("point", point_data, num_vertices),
                                  ("cell", cell_data, num_cells)):
        for name, value in _items(arrays, f"{assoc}_data"):
            label = f"{assoc}_data[{name!r}]"
            if assoc == "cell" and num_cells == 0:
                raise InvalidArgumentError(f"{label}: cell data on a mesh without cells")
            if isinstance(value, Static):
                vals, c = _static_values(value.values, label, tuples)
                decls.append(_Decl(name, assoc, vals.dtype, c, True, vals))
            else:
                vals = _varying_values(value, label, num_frames, tuples)
                decls.append(_Decl(name, assoc, vals.dtype, vals.shape[2], False, vals))
    if len(decls) > int(_core.MAX_ARRAYS):
        raise InvalidArgumentError(f"{len(decls)} arrays; a file holds at most "
                                   f"{int(_core.MAX_ARRAYS)}")
    _apply_bounds(decls, bounds)
    return decls


def declare_stream(point_data: ArraysLike, cell_data: ArraysLike, bounds: BoundsLike
                   ) -> list[_Decl]:
    """The arrays of the streaming Encoder: ArraySpec declarations (time-varying) and
    static arrays (values checked when the vertex count is known)."""
    decls: list[_Decl] = []
    for assoc, arrays in (("point", point_data), ("cell", cell_data)):
        for name, value in _items(arrays, f"{assoc}_data"):
            label = f"{assoc}_data[{name!r}]"
            if isinstance(value, Static):
                arr = _as_values(value.values, label)
                ncomp = 1 if arr.ndim == 1 else (arr.shape[1] if arr.ndim == 2 else 0)
                decls.append(_Decl(name, assoc, arr.dtype, _components(ncomp, label)
                                   if arr.ndim in (1, 2) else 0, True, arr))
            elif isinstance(value, ArraySpec):
                try:
                    dt = np.dtype(value.dtype)
                except TypeError:
                    raise TypeError(f"{label}: {value.dtype!r} is not a dtype") from None
                dt = _dtype_of(np.zeros(0, dt), label)
                c = operator.index(value.components)
                decls.append(_Decl(name, assoc, dt, _components(c, label), False))
            else:
                raise TypeError(
                    f"{label}: the streaming Encoder takes pystm.ArraySpec(dtype, "
                    f"components) for a time-varying array (its values come with each "
                    f"push) or pystm.static(values), not {type(value).__name__}")
    _apply_bounds(decls, bounds)
    return decls


def check_static(decls: list[_Decl], num_vertices: int, num_cells: int) -> None:
    """Check (and shape [1, N, C]) the static arrays' values once N is known."""
    for d in decls:
        if d.association == "cell" and num_cells == 0:
            raise InvalidArgumentError(f"{d.label}: cell data on a mesh without cells")
        if d.static:
            tuples = num_vertices if d.association == "point" else num_cells
            assert d.values is not None
            if d.values.ndim == 3 and d.values.shape[0] == 1:
                continue
            d.values, _ = _static_values(d.values, d.label, tuples)


def batch_values(decls: list[_Decl], point_data: ArraysLike, cell_data: ArraysLike,
                 frames: int, num_vertices: int, num_cells: int, single: bool
                 ) -> list[tuple[_Decl, npt.NDArray[Any]]]:
    """The values of every time-varying array for one push, checked (all of them,
    nothing else) before anything is pushed."""
    given: dict[tuple[str, str], Any] = {}
    for assoc, arrays in (("point", point_data), ("cell", cell_data)):
        for name, value in _items(arrays, f"{assoc}_data"):
            given[(assoc, name)] = value
    out = []
    for d in decls:
        key = (d.association, d.name)
        if d.static:
            if key in given:
                raise InvalidArgumentError(
                    f"push: {d.label} is static: its values were given to the Encoder")
            continue
        if key not in given:
            raise InvalidArgumentError(
                f"push: {d.label} is time-varying: its values for these {frames} frame(s) "
                f"must come with the positions")
        tuples = num_vertices if d.association == "point" else num_cells
        out.append((d, _varying_values(given.pop(key), d.label, frames, tuples, d.dtype,
                                       d.components, single)))
    if given:
        names = ", ".join(f"{a}_data[{n!r}]" for a, n in given)
        raise InvalidArgumentError(f"push: {names} not declared to the Encoder "
                                   f"(declare arrays with point_data=/cell_data= there)")
    return out


# -- reading ------------------------------------------------------------------------

class ArrayReader:
    """Lazy access to one array of a :class:`pystm.Reader`, frame by frame, indexed as
    the reader's own frames are: ``a[t]`` is frame t's values as a new array of the
    array's dtype, ``[N, C]`` (``[N]`` for one component: :attr:`shape`);
    ``a[i:j:k]``, ``a[[i, j]]``, a boolean mask or an integer array give
    ``[n, N, C]`` (``[n, N]``).  A static array gives its one set of values at every
    frame (:attr:`values` reads it once).  Nothing is decoded before it is indexed.
    """

    def __init__(self, reader: "Reader", index: int,
                 info: tuple[bytes, int, int, int, int, float, float, float, int]) -> None:
        raw, assoc, dtype, comps, flags, mx, rel, rng, tuples = info
        self._reader = reader
        self._index = int(index)
        self._name = raw.decode("utf-8", "surrogateescape")
        self._association = _ASSOC_NAME.get(int(assoc), str(assoc))
        if int(dtype) not in _NUMPY_OF:
            raise InvalidArgumentError(f"array {self._name!r}: unknown dtype {dtype}")
        self._dtype = _NUMPY_OF[int(dtype)]
        self._components = int(comps)
        self._static = bool(int(flags) & int(_core.ARRAY_STATIC))
        self._declared = ArrayBound(float(mx), float(rel), float(rng))
        self._tuples = int(tuples)
        self._stats: Optional[ArrayStats] = None

    @property
    def name(self) -> str:
        """The array's name."""
        return self._name

    @property
    def association(self) -> str:
        """``"point"`` (one tuple per vertex) or ``"cell"`` (one per cell)."""
        return self._association

    @property
    def index(self) -> int:
        """The array's index in the file (declaration order, both associations)."""
        return self._index

    @property
    def dtype(self) -> np.dtype[Any]:
        """The numpy dtype every read returns (the array's own)."""
        return self._dtype

    @property
    def components(self) -> int:
        """Components per tuple (1..9)."""
        return self._components

    @property
    def static(self) -> bool:
        """True for a static array (one set of values for every frame)."""
        return self._static

    @property
    def num_tuples(self) -> int:
        """Tuples per frame: the vertex count or the cell count."""
        return self._tuples

    @property
    def shape(self) -> tuple[int, ...]:
        """The shape of one frame's values: (N, C), or (N,) for one component."""
        return (self._tuples,) if self._components == 1 else (self._tuples, self._components)

    @property
    def declared_bound(self) -> ArrayBound:
        """The bound as the encoder was given it (:class:`ArrayBound`)."""
        return self._declared

    @property
    def stats(self) -> ArrayStats:
        """What the file records of this array (``stm_decoder_array_stats``: reads
        every segment's array chunk, decodes none)."""
        self._reader._check_open("stats")
        if self._stats is None:
            self._stats = _stats_from(self._reader._dec.array_stats(self._index), self._name,
                                      self._association, self._dtype, self._components,
                                      self._static, self._declared)
        return self._stats

    @property
    def bound(self) -> float:
        """The absolute bound its values were coded with (0: stored exactly)."""
        return self.stats.bound

    def __len__(self) -> int:
        return len(self._reader)

    def _shaped(self, values: npt.NDArray[Any]) -> npt.NDArray[Any]:
        return values.reshape(values.shape[:-1]) if self._components == 1 else values

    def read(self, first: int = 0, count: Optional[int] = None) -> npt.NDArray[Any]:
        """``count`` consecutive frames from ``first`` (default: to the end),
        ``[count, N, C]`` (``[count, N]``; ``stm_decoder_read_array``)."""
        n = len(self._reader)
        if count is None:
            count = n - first
        if first < 0 or count < 0 or first + count > n:
            raise IndexError("frame range out of range")
        return self._shaped(self._reader._dec.read_array(self._index, first, count))

    @property
    def values(self) -> npt.NDArray[Any]:
        """A static array's values, ``[N, C]`` (``[N]``); ValueError for a
        time-varying array (index it by frame)."""
        if not self._static:
            raise ValueError(f"{self._association} array {self._name!r} is time-varying: "
                             f"index it by frame")
        if len(self._reader) == 0:
            raise IndexError("the stream has no readable frame")
        return self[0]

    def __getitem__(self, index: object) -> npt.NDArray[Any]:
        r = self._reader
        r._check_open(f"{self._association}_data[{self._name!r}][...]")
        n = len(r)
        dec = r._dec
        if isinstance(index, slice):
            start, stop, step = index.indices(n)
            if step == 1:
                return self._shaped(dec.read_array(self._index, start, max(0, stop - start)))
            steps = np.arange(start, stop, step, dtype=np.uint64)
            return self._shaped(dec.read_array_indices(self._index, steps))
        if isinstance(index, tuple):
            raise TypeError("a[t, v]: multi-axis indexing is not supported; select frames, "
                            "then index the returned array (a[t][v])")
        if not isinstance(index, (bool, np.bool_)):
            try:
                t = operator.index(cast(SupportsIndex, index))
            except TypeError:
                pass
            else:
                if not -n <= t < n:
                    raise IndexError(f"frame index {t} is out of range for {n} frames")
                return self._shaped(dec.read_array(self._index, t + n if t < 0 else t, 1)[0])
        idx = r._frame_indices(index)
        flat = np.ascontiguousarray(idx.reshape(-1), dtype=np.uint64)
        values = self._shaped(dec.read_array_indices(self._index, flat))
        return values.reshape(idx.shape + values.shape[1:])

    def __iter__(self) -> Iterator[npt.NDArray[Any]]:
        self._reader._check_open("iter")
        for t in range(len(self._reader)):
            yield self[t]

    def __repr__(self) -> str:
        kind = "static" if self._static else "time-varying"
        return (f"<pystm.ArrayReader {self._association} {self._name!r}: {self._dtype}, "
                f"{self._components} component(s), {kind}>")


class ArrayMap(Mapping[str, ArrayReader]):
    """The arrays of one association of a :class:`pystm.Reader` by name, in
    declaration order (a read-only mapping of :class:`ArrayReader`)."""

    def __init__(self, arrays: list[ArrayReader]) -> None:
        self._arrays = {a.name: a for a in arrays}

    def __getitem__(self, name: str) -> ArrayReader:
        try:
            return self._arrays[name]
        except KeyError:
            raise KeyError(f"no array {name!r}; the arrays are: "
                           f"{', '.join(self._arrays) or 'none'}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._arrays)

    def __len__(self) -> int:
        return len(self._arrays)

    def __repr__(self) -> str:
        return "{" + ", ".join(f"{k!r}: {v!r}" for k, v in self._arrays.items()) + "}"
