"""Format 1.2 in pystm (issue 14): float64 in and out, the recorded error figures
(ErrorStats), missed targets (TargetMissedError / accept_miss) and the motion metric.

Every figure is checked against an independent computation in float64 numpy of the
definitions of docs/metrics.md, on what a decode returns; nothing compares compressed
bytes to stored ones."""

from __future__ import annotations

import io
import math
import pickle
import time
import warnings
from pathlib import Path
from typing import Any, Optional

import numpy as np
import pytest

import pystm
from conftest import load_cut

TARGET_KG = 0.5  # the KG target asked for (0.5.0's default)
TARGET_MOTION = 5.0  # libstm's default target_motion
# A figure measured at its target may exceed it by the rounding of the sums.
SLACK = 1 + 1e-6


# -- independent float64 metrics (docs/metrics.md) -----------------------------------
def kg64(a: np.ndarray, b: np.ndarray) -> float:
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    spread = np.linalg.norm(a - a.mean(axis=1, keepdims=True))
    return 100.0 * float(np.linalg.norm(a - b) / spread) if spread > 0 else math.nan


def motion64(a: np.ndarray, b: np.ndarray) -> float:
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    da, db = a - a[:1], b - b[:1]
    return 100.0 * float(np.linalg.norm(da - db) / np.linalg.norm(da))


def max64(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)).max())


def diag64(a: np.ndarray) -> float:
    pts = np.asarray(a, np.float64).reshape(-1, 3)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (from a random unit quaternion)."""
    w, x, y, z = (q := rng.normal(size=4)) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def decode_all(data: bytes) -> np.ndarray:
    with pystm.open(data) as r:
        return r[:]


# -- float64 in and out ---------------------------------------------------------------
@pytest.fixture(scope="module")
def far_figure(bone: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """bone scaled to 1.8 units tall and placed near (5e5, 4e6, 0), in float64: a
    body where float32 holds only 0.25-0.5 units (its spacing at 4e6)."""
    verts, faces = bone
    v = verts.astype(np.float64)
    height = np.ptp(v[0].reshape(-1, 3), axis=0).max()
    v = v * (1.8 / height)
    return v - v[0].mean(axis=0) + np.array([5e5, 4e6, 0.0]), faces


def test_float64_far_from_origin_round_trip(far_figure: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = far_figure
    assert np.spacing(np.float32(4e6)) == 0.25  # what float32 would keep of it

    data = pystm.encode(verts, faces)
    with pystm.open(data) as r:
        assert r.input_precision == 64 and r.dtype == np.float64
        back = r[:]
        assert back.dtype == np.float64 and back.shape == verts.shape
        # Every way of reading gives float64, the same values.
        assert r[3].dtype == np.float64 and np.array_equal(r[3], back[3])
        assert r[-1].dtype == np.float64 and np.array_equal(r[-1], back[-1])
        assert np.array_equal(r[1:9:3], back[1:9:3]) and r[1:9:3].dtype == np.float64
        assert np.array_equal(r[[5, 2, 5]], back[[5, 2, 5]])
        assert r.read(10, 4).dtype == np.float64 and np.array_equal(r.read(10, 4), back[10:14])
        assert np.array_equal(np.stack(list(r)), back)
    kg = kg64(verts, back)
    assert kg <= TARGET_KG * SLACK
    assert kg > 0.05 * TARGET_KG  # the rate control spent its budget, it did not go lossless
    assert data.stats.kg_percent == pytest.approx(kg, rel=1e-6)
    # A float32 reading would be off by up to 0.125 in y; this decode is not.
    assert max64(verts, back) < 0.05

    bound = 1e-4  # 5.6e-5 of the body's height: far below float32's 0.25 here
    data = pystm.encode(verts, faces, max_error=bound)
    back = decode_all(data)
    assert back.dtype == np.float64
    err = max64(verts, back)
    assert err <= bound
    assert err <= data.stats.max_error * SLACK  # the record is an upper bound
    assert not data.stats.missed and pystm.open(data).params["max_error"] == bound


def test_float32_stays_float32(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    assert verts.dtype == np.float32
    data = pystm.encode(verts, faces)
    with pystm.open(data) as r:
        assert r.input_precision == 32 and r.dtype == np.float32
        for frames in (r[0], r[:], r[2:10:2], r[[1, 3]], r.read(4, 2), next(iter(r))):
            assert frames.dtype == np.float32
        assert kg64(verts, r[:]) <= TARGET_KG * SLACK
    # Streaming: float32 pushes give the one-shot bytes; one float64 push marks the file.
    out = io.BytesIO()
    with pystm.Encoder(out, faces) as enc:
        enc.push(verts[:30])
        enc.push(verts[30:])
    assert out.getvalue() == data
    out = io.BytesIO()
    with pystm.Encoder(out, faces) as enc:
        enc.push(verts[:30])
        enc.push(verts[30:].astype(np.float64))
    with pystm.open(out.getvalue()) as r:
        assert r.input_precision == 64 and r[:].dtype == np.float64
        assert kg64(verts, r[:]) <= TARGET_KG * SLACK


def test_float64_metrics_keep_precision(far_figure: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = far_figure
    back = decode_all(pystm.encode(verts, faces))
    # Shifted in double before float32: the figures of the float64 definitions.
    assert pystm.metrics.kg_error(verts, back) == pytest.approx(kg64(verts, back), rel=1e-5)
    assert pystm.metrics.motion_error(verts, back) == pytest.approx(motion64(verts, back),
                                                                   rel=1e-4)
    assert pystm.metrics.max_error(verts, back) == pytest.approx(max64(verts, back), rel=1e-4)
    assert pystm.metrics.bbox_diagonal(verts) == pytest.approx(diag64(verts), rel=1e-12)


# -- ErrorStats -----------------------------------------------------------------------
def _same_stats(a: pystm.ErrorStats, b: pystm.ErrorStats) -> bool:
    fields = ("kg_percent", "max_error", "motion_percent", "kg_num", "kg_den", "motion_num",
              "motion_den", "num_frames", "missed", "missed_bits", "recorded")
    return all(getattr(a, f) == getattr(b, f) for f in fields) and (
        a.sted == b.sted or (math.isnan(a.sted) and math.isnan(b.sted)))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_stats_match_the_decode(bone: tuple[np.ndarray, np.ndarray], dtype: Any) -> None:
    verts, faces = bone
    verts = verts.astype(dtype)
    # Four segments, so that the file's record combines several.
    params = dict(long_block_frames=16)
    data = pystm.encode(verts, faces, **params)
    assert isinstance(data, bytes) and isinstance(data, pystm.Encoded)
    with pystm.open(data) as r:
        back = r[:]
        st = r.stats
        segs = r.segments
        assert len(segs) == 4
        assert all(_same_stats(s.stats, r.segment_stats(s.index)) for s in segs if s.stats)
        assert _same_stats(r.segment_stats(-1), segs[-1].stats)  # type: ignore[arg-type]
        with pytest.raises(IndexError):
            r.segment_stats(4)
    assert _same_stats(st, data.stats)  # what the encoder said is what the file says
    assert st.recorded and st.ok and st.missed == frozenset() and st.missed_bits == 0
    assert st.num_frames == len(verts)
    # KG of the stats against pystm.metrics (the C metric) and float64 numpy.
    assert st.kg_percent == pytest.approx(pystm.metrics.kg_error(verts, back), rel=1e-6)
    assert st.kg_percent == pytest.approx(kg64(verts, back), rel=1e-6)
    assert st.kg_percent == pytest.approx(100 * math.sqrt(st.kg_num / st.kg_den), rel=1e-12)
    assert st.kg_percent <= TARGET_KG * SLACK
    assert st.motion_percent == pytest.approx(motion64(verts, back), rel=1e-5)
    assert st.motion_percent <= TARGET_MOTION * SLACK
    assert max64(verts, back) <= st.max_error * SLACK
    assert st.max_error == pytest.approx(max64(verts, back), rel=1e-5)
    # The file's record is its segments' records combined.
    seg_stats = [s.stats for s in segs if s.stats is not None]
    assert sum(s.num_frames for s in seg_stats) == st.num_frames
    assert sum(s.kg_num for s in seg_stats) == pytest.approx(st.kg_num, rel=1e-12)
    assert sum(s.kg_den for s in seg_stats) == pytest.approx(st.kg_den, rel=1e-12)
    assert max(s.max_error for s in seg_stats) == st.max_error
    for s, seg in zip(seg_stats, segs):
        sl = slice(seg.first_frame, seg.first_frame + seg.num_frames)
        assert s.kg_percent == pytest.approx(kg64(verts[sl], back[sl]), rel=1e-5)
    # Streaming: Encoder.stats while it runs, after finish and after close.
    out = io.BytesIO()
    enc = pystm.Encoder(out, faces, **params)
    with pytest.raises(pystm.BadStateError):
        enc.stats  # nothing open yet
    enc.push(verts[:40])
    assert enc.stats.num_frames == 32  # two segments of 16 written so far
    enc.push(verts[40:])
    enc.finish()
    enc.close()
    assert _same_stats(enc.stats, st) and out.getvalue() == data
    assert "KG" in st.describe() and "missed" not in st.describe()
    again = pickle.loads(pickle.dumps(data))
    assert type(again) is pystm.Encoded and again == data and _same_stats(again.stats, st)


# -- missed targets -------------------------------------------------------------------
@pytest.fixture(scope="module")
def frozen(bone: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """bone's motion scaled by 1e-6 about frame 0 (float64), encoded with the motion
    target UNREACHABLE sets: libstm codes such a series as its first frame plus the
    displacement (the 5 % default is kept, test_small_motion_* below), but no codec
    gets within 1e-6 % of a motion, so that target is missed."""
    verts, faces = bone
    v = verts.astype(np.float64)
    return v[:1] + 1e-6 * (v - v[:1]), faces


UNREACHABLE = {"target_motion": 1e-6}


def _check_missed(e: pystm.TargetMissedError) -> None:
    assert isinstance(e, pystm.STMError) and e.status == 9
    assert "complete" in str(e) and "accept_miss=True" in str(e)
    assert e.stats is not None and "motion" in e.stats.missed
    assert e.stats.missed_bits & 2 and e.stats.motion_percent > UNREACHABLE["target_motion"]
    assert e.detail and "motion" in e.detail


def test_target_missed_raises_with_the_complete_stream(
        frozen: tuple[np.ndarray, np.ndarray], tmp_path: Path) -> None:
    verts, faces = frozen
    with pytest.raises(pystm.TargetMissedError) as info:
        pystm.encode(verts, faces, **UNREACHABLE)
    e = info.value
    _check_missed(e)
    assert e.data is not None and e.path is None
    with pystm.open(e.data) as r:  # complete and valid
        assert len(r) == len(verts) and not r.is_truncated
        assert r.stats.missed == e.stats.missed  # type: ignore[union-attr]
        # libstm's record of the motion is only float32-accurate here (its squared
        # motion is 0.36 % above the float64 sum for motions this small): 1 %.
        assert motion64(verts, r[:]) == pytest.approx(e.stats.motion_percent,  # type: ignore[union-attr]
                                                      rel=1e-2)

    # encode_file: the file is in place, complete.
    path = tmp_path / "frozen.stm"
    with pytest.raises(pystm.TargetMissedError) as info:
        pystm.encode_file(path, verts, faces, **UNREACHABLE)
    _check_missed(info.value)
    assert info.value.path == str(path) and str(path) in str(info.value)
    assert not list(tmp_path.glob("*.partial"))
    with pystm.open(path) as r:
        assert len(r) == len(verts) and r.stats.missed == frozenset({"motion"})

    # The streaming encoder as a context manager: raised on leaving the block.
    out = io.BytesIO()
    with pytest.raises(pystm.TargetMissedError):
        with pystm.Encoder(out, faces, **UNREACHABLE) as enc:
            enc.push(verts)
    assert len(pystm.open(out.getvalue())) == len(verts)
    assert enc.stats.missed == frozenset({"motion"})
    with pytest.raises(pystm.BadStateError):
        enc.finish()  # finished: the miss is not a failure to retry


def test_accept_miss_warns(frozen: tuple[np.ndarray, np.ndarray], tmp_path: Path) -> None:
    verts, faces = frozen
    with pytest.warns(pystm.TargetMissedWarning) as rec:
        data = pystm.encode(verts, faces, accept_miss=True, **UNREACHABLE)
    w = rec[0].message
    assert isinstance(w, pystm.TargetMissedWarning) and isinstance(w, UserWarning)
    assert w.stats is not None and w.stats.missed == frozenset({"motion"}) and w.detail
    assert data.stats.missed == frozenset({"motion"}) and not data.stats.ok
    assert len(decode_all(data)) == len(verts)

    with pytest.warns(pystm.TargetMissedWarning):
        n = pystm.encode_file(tmp_path / "a.stm", verts, faces, accept_miss=True,
                             **UNREACHABLE)
    assert n == (tmp_path / "a.stm").stat().st_size

    enc = pystm.Encoder(tmp_path / "b.stm", faces, **UNREACHABLE)
    enc.push(verts)
    with pytest.warns(pystm.TargetMissedWarning):
        enc.finish(accept_miss=True)
    enc.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning would fail here
        with pytest.warns(pystm.TargetMissedWarning):
            with pystm.Encoder(tmp_path / "c.stm", faces, accept_miss=True,
                               **UNREACHABLE) as enc:
                enc.push(verts)
    # The motion target off: nothing is missed, no warning, no exception.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        data = pystm.encode(verts, faces, target_motion=0)
    assert data.stats.ok and pystm.open(data).params["target_motion"] == 0


def test_every_status_maps_to_its_exception() -> None:
    from pystm import _errors

    expected = {1: pystm.InvalidArgumentError, 2: pystm.OutOfMemoryError, 3: pystm.STMIOError,
                4: pystm.CorruptDataError, 5: pystm.TruncatedError, 6: pystm.UnsupportedError,
                7: pystm.BadStateError, 8: pystm.NumericError, 9: pystm.TargetMissedError}
    for status, cls in expected.items():
        e = _errors._from_status(status, "ctx", "why")
        assert type(e) is cls and e.status == status and e.detail == "why"
        assert str(e).startswith("ctx: ") and str(e).endswith(": why")
    assert type(_errors._from_status(42, "ctx", "")) is pystm.STMError
    assert issubclass(pystm.TargetMissedError, pystm.STMError)
    assert not issubclass(pystm.TargetMissedError, ValueError)
    assert pystm.parameters()["target_motion"].default == TARGET_MOTION
    assert pystm.parameters()["target_motion"].id == 23


# -- the motion metric ----------------------------------------------------------------
def test_motion_error_metric(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = bone
    rng = np.random.default_rng(7)
    noisy = verts + rng.normal(scale=1e-3, size=verts.shape).astype(np.float32)
    got = pystm.metrics.motion_error(verts, noisy)
    assert got == pytest.approx(motion64(verts, noisy), rel=1e-5) and got > 0
    assert pystm.metrics.motion_error(verts, verts) == 0.0
    # A common translation of the decode changes nothing; with references, the
    # displacement is taken from them (the first frame of a file whose later frames
    # these are).
    assert pystm.metrics.motion_error(verts, noisy + 3) == pytest.approx(got, rel=1e-4)
    ref, dref = verts[0], noisy[0]
    sub = pystm.metrics.motion_error(verts[30:], noisy[30:], ref, dref)
    a, b = verts[30:].astype(np.float64) - ref, noisy[30:].astype(np.float64) - dref
    assert sub == pytest.approx(100 * np.linalg.norm(a - b) / np.linalg.norm(a), rel=1e-5)
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.metrics.motion_error(verts, noisy, reference=ref)  # one without the other
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.metrics.motion_error(verts[:1].repeat(3, 0), verts[:1].repeat(3, 0))  # no motion
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.metrics.motion_error(verts, noisy[:, :10])


# -- small motion at the defaults -----------------------------------------------------
@pytest.mark.parametrize("name", ["bone", "samba"])
def test_small_motion_meets_the_motion_target(name: str) -> None:
    """The animation's motion scaled by 1e-4 about frame 0, float32 and float64, at
    the default settings: libstm 0.2 keeps the motion error within 5 % (it tightens
    the KG target of the segment) rather than raising TargetMissedError.  Which of the
    two happens is asserted: the first."""
    verts, faces = load_cut(name, 60)
    v = verts.astype(np.float64)
    small = v[:1] + 1e-4 * (v - v[:1])
    for x in (small, small.astype(np.float32)):
        data = pystm.encode(x, faces)  # TargetMissedError would fail the test here
        back = decode_all(data)
        assert back.dtype == x.dtype
        motion = motion64(x, back)
        assert motion <= TARGET_MOTION * SLACK
        assert data.stats.motion_percent == pytest.approx(motion, rel=1e-2)
        assert kg64(x, back) <= TARGET_KG * SLACK
        assert data.stats.ok


# -- property test: rigid motions, offsets and scales ---------------------------------
def _grid_of(x: np.ndarray) -> float:
    """An upper estimate of the finest step libstm resolves for float64 input: the
    float32 spacing of its relative coordinates (its origin is the body's centre, so
    they reach the body's extent at most) or the float64 spacing of the input itself
    at its magnitude, which decoding's origin + value rounds to, whichever is larger."""
    m = float(np.abs(x).max())
    return max(float(np.spacing(np.float32(diag64(x)))), float(np.spacing(np.float64(m))))


def _encode(x: np.ndarray, faces: np.ndarray, **params: Any
            ) -> tuple[Optional[pystm.Encoded], Optional[pystm.STMError]]:
    try:
        return pystm.encode(x, faces, **params), None
    except pystm.InvalidArgumentError as e:
        return None, e


@pytest.mark.parametrize("name,frames,random_cases", [("bone", 60, 7), ("samba", 30, 1)])
def test_rigid_motions_offsets_and_scales(name: str, frames: int, random_cases: int) -> None:
    """Random rigid motions, offsets up to 1e7 and uniform scales 1e-6..1e6, float32
    and float64 input: every target (KG by default, max_error_rel, max_error) is met
    on the decode, and float64 files stay within 2 % of the untransformed input's size
    at the same relative target.

    Refusals (InvalidArgumentError at the first frame) are accepted only where they
    are explained: for float32 input, a bound below the float32 spacing at the
    coordinates' magnitude (what a float32 reading can hold); for float64 input, a
    bound below 1e4 steps of the grid libstm resolves there (_grid_of: float32 at the
    relative coordinates, or float64 itself at the coordinates' magnitude, e.g. scale
    1e-6 at 1e7).  bone: 60 frames, the corner cases and 7 random ones; samba (9971
    vertices): 30 frames, three corners and one random."""
    verts, faces = load_cut(name, frames)
    v0 = verts.astype(np.float64)
    diag0 = diag64(v0)
    rel = 1e-3
    # The KG target (0.5.0's default) explicitly: the visual default's retries land a
    # few per cent apart under rigid motions (test_codec.py covers its promises).
    targets: list[dict[str, float]] = [{"target_kg": TARGET_KG}, {"max_error_rel": rel},
                                       {"max_error": rel * diag0}]
    base = [len(pystm.encode(v0, faces, **t)) for t in targets]

    rng = np.random.default_rng(20261218)
    cases = [(1.0, 0.0), (1e-6, 0.0), (1e6, 0.0), (1.0, 1e7), (1e6, 1e7), (1e-6, 1e7),
             (1e-3, 1e7)]
    if name != "bone":
        cases = [(1e-6, 0.0), (1e6, 1e7), (1e-3, 1e7)]
    for _ in range(random_cases):
        cases.append((10.0 ** rng.uniform(-6, 6), 10.0 ** rng.uniform(0, 7)))
    start = time.perf_counter()
    sizes: list[tuple[float, float, str, int, float, float]] = []
    refused: list[str] = []
    for scale, offset in cases:
        direction = rng.normal(size=3)
        x64 = scale * (v0 @ rotation(rng).T) + offset * direction / np.abs(direction).max()
        for dtype in (np.float64, np.float32):
            x = x64.astype(dtype)
            d = diag64(x)
            for target, base_size in zip(targets, base):
                t = {k: (val * scale if k == "max_error" else val) for k, val in target.items()}
                bound = t.get("max_error", t.get("max_error_rel", 0) * d)
                what = f"{dtype.__name__} scale {scale:.3g} offset {offset:.3g} {t}"
                data, err = _encode(x, faces, **t)
                if err is not None:
                    refused.append(f"{what}: {err.detail}")
                    if dtype == np.float32:
                        m = float(np.abs(x).max())
                        assert d == 0 or "finer than float32 can hold" in err.detail, what
                        assert bound < float(np.spacing(np.float32(m))), what
                    else:
                        # At the first frame ("finer than float32 can hold") or, for a
                        # bound libstm tightened on a retry, at finish ("below the
                        # float32 resolution").
                        assert "float32" in err.detail, (what, err.detail)
                        assert _grid_of(x) > 1e-4 * d, (what, err.detail)
                    continue
                assert data is not None
                back = decode_all(data)
                assert back.dtype == x.dtype, what
                assert data.stats.ok, what
                if "target_kg" in target:
                    kg = kg64(x, back)
                    if math.isnan(kg):  # float32 collapsed the body to one point
                        assert np.array_equal(back, x), what
                    else:
                        assert kg <= TARGET_KG * SLACK, (what, kg)
                else:
                    assert max64(x, back) <= bound, (what, max64(x, back), bound)
                if dtype == np.float64:
                    change = len(data) / base_size - 1
                    levels = d / _grid_of(x)
                    sizes.append((scale, offset, ",".join(target), len(data), change,
                                  levels))
    elapsed = time.perf_counter() - start
    print(f"\n{name}: {len(cases)} cases in {elapsed:.1f} s; base sizes {base}; refused:")
    for line in refused:
        print("  " + line)
    for row in sizes:
        print("float64 scale %.3g offset %.3g %s: %d bytes (%+.2f %%), %.3g grid steps"
              % (row[:4] + (100 * row[4], row[5])))
    # (A float64 case was refused only where float32 at the relative coordinates
    # explains it: asserted above.)
    # Size: within 2 % of the untransformed input's at the same relative target.  A
    # body of fewer than 1e4 steps of that grid (scale 1e-6 at 1e7: about 1000 steps of
    # float64 itself across the body, so a bound of 1e-3 of its diagonal is one step,
    # and the double rounding of origin + value, which libstm takes from the bound,
    # costs 8-14 % more bits) is not held to it: reported as an expected failure,
    # never passed silently.
    held = [r for r in sizes if r[5] >= 1e4]
    over = [r for r in held if abs(r[4]) >= 0.02]
    assert not over, over
    assert len(held) >= 3 * (len(cases) - 2)
    limited = [r for r in sizes if r[5] < 1e4 and abs(r[4]) >= 0.02]
    if limited:
        pytest.xfail("a body of fewer than 1e4 steps of its own float64 grid grows (the "
                     "double rounding of the decode is taken from the bound): " + "; ".join(
                         "scale %.3g offset %.3g %s %+.1f %%" % (r[0], r[1], r[2], 100 * r[4])
                         for r in limited))
