"""What an encode achieved: :class:`ErrorStats`, the ``stm_error_stats`` of stm.h."""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import _core

__all__ = ["ErrorStats", "MISSED_NAMES"]

#: The ``STM_MISSED_*`` bits of stm.h by the names :attr:`ErrorStats.missed` uses.
MISSED_NAMES: dict[str, int] = {
    "kg": int(_core.MISSED_KG),
    "motion": int(_core.MISSED_MOTION),
    "bound": int(_core.MISSED_BOUND),
    "sted": int(_core.MISSED_STED),
    "array": int(_core.MISSED_ARRAY),
    "normal": int(_core.MISSED_NORMAL),
}


@dataclass(frozen=True)
class ErrorStats:
    """What a segment, a file or an encoder achieved (``stm_error_stats``, format 1.2),
    as the encoder measured it against the input as pushed (in double, relative to
    each segment's origin), over every frame and coordinate the record covers.

    Attributes:
        kg_percent: KG error in percent (NaN if the shape has no spread).
        max_error: largest absolute coordinate error (for float64 input an upper
            bound: the float32 rounding of the relative coordinates is added).
        motion_percent: motion error in percent, from the file's first frame (NaN
            when nothing moves); see :func:`pystm.metrics.motion_error`.
        sted: STED (a fraction) of each segment on its own, frame-weighted over
            segments; NaN when not measured (no edges, or no record).
        kg_num, kg_den, motion_num, motion_den: the sums behind the figures (squared
            error, squared spread about each frame's centroid, squared motion error,
            squared motion), so that records combine.
        num_frames: frames covered.
        missed: the promises missed, as names: ``"kg"`` (``target_kg``),
            ``"motion"`` (``target_motion``), ``"bound"`` (``max_error`` /
            ``max_error_rel``), ``"sted"`` (``target_sted``, or the visual default's
            STED), ``"array"`` (an array's bound or RMS target, see
            :class:`pystm.ArrayStats`), ``"normal"`` (``target_normal`` /
            ``target_normal_p95`` or the visual default's, reported by the encoder
            only: a file's records do not hold it); empty when every one was kept.
        missed_bits: the same as the ``STM_MISSED_*`` bits of stm.h.
        recorded: False for files before format 1.2, which record no figures (the
            others are then NaN or 0).
    """

    kg_percent: float
    max_error: float
    motion_percent: float
    sted: float
    kg_num: float
    kg_den: float
    motion_num: float
    motion_den: float
    num_frames: int
    missed: frozenset[str]
    missed_bits: int
    recorded: bool

    @classmethod
    def _from_core(cls, row: tuple[float, float, float, float, float, float, float, float,
                                   int, int, int]) -> "ErrorStats":
        kg, mx, motion, sted, kn, kd, mn, md, frames, bits, recorded = row
        names = frozenset(name for name, bit in MISSED_NAMES.items() if int(bits) & bit)
        return cls(float(kg), float(mx), float(motion), float(sted), float(kn), float(kd),
                   float(mn), float(md), int(frames), names, int(bits), bool(recorded))

    @property
    def ok(self) -> bool:
        """True when no promise was missed."""
        return self.missed_bits == 0

    def describe(self) -> str:
        """A one-line summary: KG, motion and largest errors, and what was missed."""
        if not self.recorded:
            return "no error figures recorded (a file before format 1.2)"

        def pct(x: float) -> str:
            return "n/a" if math.isnan(x) else f"{x:.4g} %"

        text = (f"KG {pct(self.kg_percent)}, motion {pct(self.motion_percent)}, "
                f"max error {self.max_error:.4g}")
        if not math.isnan(self.sted):
            text += f", STED {self.sted:.4g}"
        if self.missed:
            text += ", missed: " + ", ".join(n for n in MISSED_NAMES if n in self.missed)
        return text
