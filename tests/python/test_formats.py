"""pystm.formats: PC2, MDD, OBJ and OBJ sequences through the C readers and writers
of anim_io/."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import pystm
from conftest import data_paths
from pystm import formats


def test_read_shared_pc2_and_obj() -> None:
    obj, pc2 = data_paths("robot-dance")
    verts, info = formats.read_pc2(pc2)
    assert verts.dtype == np.float32 and verts.shape == (101, 1820, 3)
    assert info.format == "pc2" and info.has_times and info.times.shape == (101,)
    # Independent check of the first frame and the header against the raw bytes.
    raw = pc2.read_bytes()
    assert raw[:12] == b"POINTCACHE2\0"
    _, points, start, rate, samples = struct.unpack("<iiffi", raw[12:32])
    assert (points, samples) == (1820, 101) and (info.start, info.rate) == (start, rate)
    first = np.frombuffer(raw, "<f4", count=points * 3, offset=32).reshape(points, 3)
    np.testing.assert_array_equal(verts[0], first)
    pos, faces = formats.read_obj(obj)
    assert pos.shape == (1820, 3) and faces.shape == (3234, 3) and faces.dtype == np.uint32
    assert faces.max() < 1820


def test_load_shared() -> None:
    obj, pc2 = data_paths("bone")
    anim = formats.load(obj, pc2)
    assert anim.verts.shape == (400, 754, 3)
    assert anim.faces.shape == (1504, 3)
    assert anim.times.shape == (400,)
    with pytest.raises(pystm.InvalidArgumentError, match="vertices"):
        formats.load(data_paths("robot-dance")[0], pc2)


def test_pc2_round_trip(tmp_path, sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    path = tmp_path / "a.pc2"
    formats.write_pc2(path, verts, start=3.0, rate=0.5)
    back, info = formats.read_animation(path)
    np.testing.assert_array_equal(back, verts.astype(np.float32))
    assert info.format == "pc2" and (info.start, info.rate) == (3.0, 0.5)
    np.testing.assert_allclose(info.times, 3.0 + 0.5 * np.arange(len(verts)))


def test_mdd_round_trip(tmp_path, sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    times = np.arange(len(verts)) / 24.0
    path = tmp_path / "a.mdd"
    formats.write_mdd(path, verts, times)
    back, info = formats.read_mdd(path)
    np.testing.assert_array_equal(back, verts.astype(np.float32))
    np.testing.assert_allclose(info.times, times.astype(np.float32))
    assert not list(tmp_path.glob("a.mdd*.partial"))
    formats.write_mdd(path, verts)  # default times 0, 1, 2, ...
    np.testing.assert_array_equal(formats.read_mdd(path)[1].times, np.arange(len(verts)))
    bad = verts.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(pystm.InvalidArgumentError):
        formats.write_mdd(tmp_path / "b.mdd", bad)
    assert not (tmp_path / "b.mdd").exists() and not list(tmp_path.glob("b.mdd*.partial"))
    with pytest.raises(pystm.InvalidArgumentError):
        formats.write_mdd(tmp_path / "c.mdd", verts, times[:-1])


def test_read_mdd(tmp_path, sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    F, V, _ = verts.shape
    times = (np.arange(F) / 30).astype(">f4")
    path = tmp_path / "a.mdd"
    path.write_bytes(struct.pack(">ii", F, V) + times.tobytes()
                     + verts.astype(">f4").tobytes())
    back, info = formats.read_mdd(path)
    np.testing.assert_array_equal(back, verts.astype(np.float32))
    assert info.format == "mdd"
    np.testing.assert_array_equal(info.times, times.astype(np.float64))


def test_obj_round_trip(tmp_path, sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    path = tmp_path / "m.obj"
    formats.write_obj(path, verts[0], faces)
    pos, back = formats.read_obj(path)
    np.testing.assert_allclose(pos, verts[0], rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal(back, faces)


def test_obj_quads_need_read_obj_cells(tmp_path) -> None:
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"
    path = tmp_path / "q.obj"
    path.write_text(text)
    with pytest.raises(pystm.FormatError, match="triangle"):
        formats.read_obj(path)
    pos, cells = formats.read_obj_cells(path)
    assert list(cells.offsets) == [0, 4] and list(cells.connectivity) == [0, 1, 2, 3]
    pos2, cells2 = formats.parse_obj(text)
    np.testing.assert_array_equal(pos, pos2)
    np.testing.assert_array_equal(cells.types, cells2.types)


def test_obj_sequence_round_trip(tmp_path, sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    folder = tmp_path / "seq"
    formats.write_obj_sequence(folder, verts[:4], faces)
    assert len(list(folder.glob("*.obj"))) == 4
    back, cells = formats.read_obj_sequence(folder)
    np.testing.assert_allclose(back, verts[:4], rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal(cells.as_triangles(), faces)
    anim = formats.load(folder)
    assert anim.verts.shape == (4, verts.shape[1], 3)


def test_format_errors(tmp_path) -> None:
    bad = tmp_path / "bad.pc2"
    bad.write_bytes(b"POINTCACHE2\0" + struct.pack("<iiffi", 1, 10, 0, 1, 5) + b"\0" * 12)
    with pytest.raises(pystm.FormatError) as info:
        formats.read_pc2(bad)
    assert "bad.pc2" in str(info.value) and isinstance(info.value, ValueError)
    with pytest.raises(pystm.STMIOError):
        formats.read_pc2(tmp_path / "missing.pc2")
    bad_obj = tmp_path / "bad.obj"
    bad_obj.write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    with pytest.raises(pystm.FormatError, match="bad.obj:3"):
        formats.read_obj(bad_obj)
    with pytest.raises(pystm.InvalidArgumentError):
        formats.write_pc2(tmp_path / "x.pc2", np.full((2, 3, 3), np.nan))
    with pytest.raises(ValueError):
        formats.read_animation(bad, "abc")


def test_frame_ranges() -> None:
    obj, pc2 = data_paths("bone")
    full, info = formats.read_pc2(pc2)
    part, pinfo = formats.read_pc2(pc2, first=10, count=5)
    np.testing.assert_array_equal(part, full[10:15])
    np.testing.assert_array_equal(pinfo.times, info.times[10:15])
    assert pinfo.num_frames == info.num_frames == 400
    tail, _ = formats.read_animation(pc2, first=395, count=100)
    np.testing.assert_array_equal(tail, full[395:])
    anim = formats.load(obj, pc2, count=3)
    assert anim.verts.shape == (3, 754, 3)
    with pytest.raises(IndexError):
        formats.read_pc2(pc2, first=401)


@pytest.mark.parametrize("kwargs, name", [
    (dict(rate=float("nan")), "rate"), (dict(rate=float("inf")), "rate"),
    (dict(start=1e300), "start"), (dict(start=-1e39), "start"),
    (dict(rate=3.5e38), "rate"), (dict(start=np.float64("-inf")), "start"),
])
def test_pc2_writer_refuses_what_its_reader_refuses(tmp_path, sheet: tuple[np.ndarray, np.ndarray],
                                                    kwargs: dict, name: str) -> None:
    # Issue 19 row 12: write_pc2(rate=nan) or start=1e300 wrote a PC2 (a float32
    # header) that its reader refuses.  Refused before any file exists, naming the
    # argument.
    verts, _ = sheet
    with pytest.raises(pystm.InvalidArgumentError, match=name):
        formats.write_pc2(tmp_path / "a.pc2", verts, **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_pc2_writer_keeps_what_fits_float32(tmp_path, sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, _ = sheet
    path = tmp_path / "a.pc2"
    formats.write_pc2(path, verts, start=-3.0e38, rate=np.float32(1e-3))
    _, info = formats.read_pc2(path)
    assert info.start == np.float32(-3.0e38) and info.rate == np.float32(1e-3)
    with pytest.raises(TypeError, match="rate"):
        formats.write_pc2(path, verts, rate=True)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="start"):
        formats.write_pc2(path, verts, start="0")  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 1e300, -4e38])
def test_mdd_writer_refuses_times_its_reader_refuses(tmp_path, sheet: tuple[np.ndarray, np.ndarray],
                                                     bad: float) -> None:
    verts, _ = sheet
    times = np.arange(len(verts), dtype=np.float64)
    times[5] = bad
    with pytest.raises(pystm.InvalidArgumentError, match=r"times\[5\]"):
        formats.write_mdd(tmp_path / "a.mdd", verts, times)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("writer", ["pc2", "mdd", "obj", "obj_sequence"])
def test_writers_refuse_coordinates_beyond_float32(tmp_path, sheet: tuple[np.ndarray, np.ndarray],
                                                   writer: str) -> None:
    # float64 coordinates that become Inf in float32 are named as too large, not as
    # "NaN or infinite", and nothing is written.
    verts, faces = sheet
    verts = verts.copy()
    verts[0, 3, 2] = 1e300
    with pytest.raises(pystm.InvalidArgumentError, match="float32") as info:
        if writer == "pc2":
            formats.write_pc2(tmp_path / "a.pc2", verts)
        elif writer == "mdd":
            formats.write_mdd(tmp_path / "a.mdd", verts)
        elif writer == "obj":
            formats.write_obj(tmp_path / "a.obj", verts[0], faces)
        else:
            formats.write_obj_sequence(tmp_path / "seq", verts, faces)
    assert "vertex 3" in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_writers_refuse_empty_frames_and_bad_first_index(tmp_path,
                                                         sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    for call in (lambda: formats.write_pc2(tmp_path / "a.pc2", np.zeros((2, 0, 3))),
                 lambda: formats.write_mdd(tmp_path / "a.mdd", np.zeros((2, 0, 3))),
                 lambda: formats.write_mdd(tmp_path / "a.mdd", np.zeros((0, 4, 3))),
                 lambda: formats.write_obj(tmp_path / "a.obj", np.zeros((0, 3))),
                 lambda: formats.write_obj_sequence(tmp_path / "s", verts, faces, -1)):
        with pytest.raises(pystm.InvalidArgumentError):
            call()
    with pytest.raises(TypeError):
        formats.write_obj_sequence(tmp_path / "s", verts, faces, 1.5)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []
