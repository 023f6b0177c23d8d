"""Bad input is refused before any work, with a clear exception; damaged streams give
CorruptDataError or TruncatedError; C statuses map to the STMError hierarchy."""

from __future__ import annotations

import numpy as np
import pytest

import pystm


def test_hierarchy() -> None:
    assert issubclass(pystm.InvalidArgumentError, ValueError)
    assert issubclass(pystm.OutOfMemoryError, MemoryError)
    assert issubclass(pystm.STMIOError, OSError)
    for cls in (pystm.InvalidArgumentError, pystm.OutOfMemoryError, pystm.STMIOError,
                pystm.CorruptDataError, pystm.TruncatedError, pystm.UnsupportedError,
                pystm.BadStateError, pystm.NumericError, pystm.FormatError,
                pystm.MismatchError):
        assert issubclass(cls, pystm.STMError)


@pytest.mark.parametrize("shape", [(10, 64), (10, 64, 2), (64, 3), (2, 10, 64, 3), (0,),
                                   (0, 64, 3), (10, 0, 3)])
def test_wrong_shapes(sheet: tuple[np.ndarray, np.ndarray], shape: tuple[int, ...]) -> None:
    _, faces = sheet
    with pytest.raises(pystm.InvalidArgumentError, match="shape"):
        pystm.encode(np.zeros(shape), faces)


def test_wrong_dtypes(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    with pytest.raises(TypeError):
        pystm.encode(verts.astype(np.complex64), faces)
    with pytest.raises(TypeError):
        pystm.encode(np.array([[["a", "b", "c"]]]), faces)
    with pytest.raises(TypeError):
        pystm.encode(verts, faces.astype(np.float32))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates(sheet: tuple[np.ndarray, np.ndarray], bad: float) -> None:
    verts, faces = sheet
    verts = verts.copy()
    verts[3, 7, 1] = bad
    with pytest.raises(pystm.InvalidArgumentError, match="frame 3, vertex 7"):
        pystm.encode(verts, faces)
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.metrics.kg_error(verts, verts)


def test_bad_cells(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    V = verts.shape[1]
    with pytest.raises(pystm.InvalidArgumentError, match="point id"):
        pystm.encode(verts, np.array([[0, 1, V]]))
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, np.array([[0, -1, 2]]))
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, np.array([[0, 1]]))  # 2 points: not a face
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, (None, [0, 3, 2], [0, 1, 2]))  # decreasing offsets
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, (None, [0, 3, 6], [0, 1, 2]))  # connectivity too short
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, ([5, 5], [0, 3], [0, 1, 2]))  # types of wrong length
    # C checks what fits the cell type: a triangle of 4 points, an unknown type.
    with pytest.raises(pystm.InvalidArgumentError) as info:
        pystm.encode(verts, ([5], [0, 4], [0, 1, 2, 3]))
    assert info.value.status == 1
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, ([99], [0, 3], [0, 1, 2]))


def test_bad_parameters(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    with pytest.raises(TypeError, match="unknown encoder parameter"):
        pystm.encode(verts, faces, omegaa=0.9)
    with pytest.raises(pystm.InvalidArgumentError) as info:
        pystm.encode(verts, faces, omega=1.5)
    assert info.value.status == 1 and "set_param" in str(info.value)
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, faces, block_frames=2.5)
    with pytest.raises(TypeError):
        pystm.encode(verts, faces, omega="high")
    pystm.encode(verts, faces, lambda_=0.0, mode=0)  # `lambda` is a Python keyword


def test_bad_times(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    with pytest.raises(pystm.InvalidArgumentError, match="times"):
        pystm.encode(verts, faces, np.arange(3.0))
    with pytest.raises(pystm.InvalidArgumentError):
        pystm.encode(verts, faces, np.zeros(len(verts)), mode=0)  # not increasing (C)


def test_flipped_byte_is_corrupt(bone_stream: bytes) -> None:
    reader = pystm.open(bone_stream)
    # A byte inside a late segment chunk (the header and connectivity come first, then
    # the segments, then a small index): its CRC must catch the flip when read.
    segs = reader.segments
    pos = len(bone_stream) - segs[3].bytes - segs[2].bytes // 2
    data = bytearray(bone_stream)
    data[pos] ^= 0x40
    damaged = pystm.open(bytes(data))
    np.testing.assert_array_equal(damaged[0], reader[0])  # other segments still decode
    with pytest.raises(pystm.CorruptDataError) as info:
        damaged[:]
    assert info.value.status == 4
    assert info.value.detail


def test_every_flipped_header_byte_fails_cleanly(bone_stream: bytes) -> None:
    for pos in range(0, 64):
        data = bytearray(bone_stream)
        data[pos] ^= 0xFF
        try:
            with pystm.open(bytes(data)) as r:
                r[:]
        except pystm.STMError:
            pass


def test_truncated_stream(bone_stream: bytes) -> None:
    with pytest.raises((pystm.TruncatedError, pystm.CorruptDataError)):
        pystm.open(bone_stream[:20])
    # Cut inside the last segment: the complete segments before it stay readable.
    cut = bone_stream[: len(bone_stream) - 3000]
    reader = pystm.open(cut)
    assert reader.is_truncated
    assert 0 < len(reader) < 60
    np.testing.assert_array_equal(reader[:], pystm.open(bone_stream)[: len(reader)])


def test_not_a_stream() -> None:
    with pytest.raises(pystm.CorruptDataError):
        pystm.open(b"hello, this is not an stm stream at all" * 10)


def test_missing_file(tmp_path) -> None:
    with pytest.raises(pystm.STMIOError) as info:
        pystm.open(tmp_path / "nope.stm")
    assert isinstance(info.value, OSError) and info.value.status == 3
    with pytest.raises(pystm.STMIOError):
        pystm.encode_file(tmp_path / "no" / "dir" / "x.stm", np.zeros((2, 3, 3)),
                          [[0, 1, 2]])


def test_unsupported_value_passes_through_c(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    # Whatever a mode does, an unknown value must come back as a C error, not a crash.
    verts, faces = sheet
    with pytest.raises(pystm.STMError):
        pystm.encode(verts, faces, mode=3)


def test_truncated_file_on_disk(tmp_path, bone_stream: bytes) -> None:
    path = tmp_path / "cut.stm"
    path.write_bytes(bone_stream[: len(bone_stream) // 2])
    with pystm.open(path) as reader:
        assert reader.is_truncated
        n = len(reader)
        assert n > 0 and sum(s.num_frames for s in reader.segments) == n
        np.testing.assert_array_equal(reader[n - 1], pystm.open(bone_stream)[n - 1])


def test_error_attributes() -> None:
    try:
        pystm.open(b"\0" * 100)
    except pystm.STMError as e:
        assert e.status in (4, 5) and isinstance(e.detail, str)
        assert "open_memory" in str(e)
    else:
        raise AssertionError("no error")
