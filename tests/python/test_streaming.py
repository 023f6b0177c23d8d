"""The streaming Encoder: pushing in batches (or frame by frame, to a path or a
file-like object) gives exactly the bytes of one-shot encoding."""

from __future__ import annotations

import io

import numpy as np
import pytest

import pystm

PARAMS = dict(mode=0, block_frames=16, codec=1, omega=0.999)  # bone_stream's


@pytest.mark.parametrize("batch", [1, 7, 16, 25, 60])
def test_batches_equal_one_shot(bone: tuple[np.ndarray, np.ndarray], bone_stream: bytes,
                                batch: int) -> None:
    verts, faces = bone
    out = io.BytesIO()
    with pystm.Encoder(out, faces, **PARAMS) as enc:
        for i in range(0, len(verts), batch):
            enc.push(verts[i:i + batch])
        assert enc.frames_pushed == len(verts)
    assert out.getvalue() == bone_stream


@pytest.mark.parametrize("batch", [1, 25, 60])
def test_batches_equal_one_shot_libstm_codec(bone: tuple[np.ndarray, np.ndarray],
                                             batch: int) -> None:
    # Codec 3 (the default) with its rate control and an error bound, in blocks.
    verts, faces = bone
    params = dict(mode=0, block_frames=16, target_kg=0.3, max_error=1e-3)
    out = io.BytesIO()
    with pystm.Encoder(out, faces, **params) as enc:
        for i in range(0, len(verts), batch):
            enc.push(verts[i:i + batch])
    assert out.getvalue() == pystm.encode(verts, faces, **params)


def test_single_frames_to_path(tmp_path, bone: tuple[np.ndarray, np.ndarray],
                               bone_stream: bytes) -> None:
    verts, faces = bone
    path = tmp_path / "s.stm"
    enc = pystm.Encoder(path, faces, num_vertices=verts.shape[1], **PARAMS)
    assert enc.num_vertices == verts.shape[1]
    for frame in verts:  # [V, 3] each, float32 as loaded (float64 would be kept so)
        enc.push(frame)
    # The encoder's own temporary file, PATH.XXXXXXXX.partial (stm.h).
    assert len(list(tmp_path.glob("s.stm.*.partial"))) == 1 and not path.exists()
    total = enc.finish()
    enc.close()
    assert total == path.stat().st_size == enc.bytes_written
    assert path.read_bytes() == bone_stream
    assert not list(tmp_path.glob("s.stm*.partial"))


def test_times_in_batches(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    times = np.linspace(0.0, 1.0, len(verts))
    out = io.BytesIO()
    with pystm.Encoder(out, faces, mode=0) as enc:
        enc.push(verts[:5], times[:5])
        enc.push(verts[5:], times[5:])
    assert out.getvalue() == pystm.encode(verts, faces, times, mode=0)


def test_exception_abandons_partial_file(tmp_path, bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    path = tmp_path / "a.stm"
    with pytest.raises(RuntimeError):
        with pystm.Encoder(path, faces, **PARAMS) as enc:
            enc.push(verts[:20])
            raise RuntimeError("stop")
    assert not path.exists() and not list(tmp_path.glob("a.stm*.partial"))


def test_push_after_finish_is_bad_state(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    enc = pystm.Encoder(io.BytesIO(), faces, **PARAMS)
    enc.push(verts[:3])
    enc.finish()
    with pytest.raises(pystm.BadStateError):
        enc.push(verts[:3])
    with pytest.raises(pystm.BadStateError):
        enc.finish()
    enc.close()


def test_finish_without_frames_is_bad_state(bone: tuple[np.ndarray, np.ndarray]) -> None:
    _, faces = bone
    with pytest.raises(pystm.BadStateError):
        pystm.Encoder(io.BytesIO(), faces, num_vertices=754).finish()


def test_write_errors_propagate(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone

    class Failing(io.RawIOBase):
        def writable(self) -> bool:
            return True

        def write(self, b) -> int:  # type: ignore[no-untyped-def, override]
            raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        with pystm.Encoder(Failing(), faces, **PARAMS) as enc:
            enc.push(verts)


def test_short_writes_are_completed(bone: tuple[np.ndarray, np.ndarray],
                                    bone_stream: bytes) -> None:
    verts, faces = bone

    class Trickle:
        def __init__(self) -> None:
            self.data = bytearray()

        def write(self, b: bytes) -> int:
            self.data += b[:1000]
            return min(len(b), 1000)

    sink = Trickle()
    with pystm.Encoder(sink, faces, **PARAMS) as enc:
        enc.push(verts)
    assert bytes(sink.data) == bone_stream


def test_wrong_vertex_count_in_later_push(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    with pystm.Encoder(io.BytesIO(), faces, **PARAMS) as enc:
        enc.push(verts[:2])
        with pytest.raises(pystm.InvalidArgumentError, match="vertices"):
            enc.push(verts[:2, :100])
        enc.push(verts[2:4])


def test_lambda_keyword_spellings(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    a = pystm.encode(verts, faces, mode=0, lambda_=0.5)
    b = pystm.encode(verts, faces, mode=0, **{"lambda": 0.5})
    assert a == b
    assert pystm.open(a).params["lambda"] == 0.5


def test_any_float_dtype(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    ref = pystm.encode(verts.astype(np.float32), faces, mode=0)
    # float64 stays float64: the file records it, so its bytes differ from float32's.
    wide = pystm.encode(verts, faces, mode=0)
    assert pystm.open(wide).input_precision == 64 and pystm.open(ref).input_precision == 32
    assert pystm.encode(np.asfortranarray(verts), faces, mode=0) == wide
    assert pystm.encode(np.asarray(verts, np.longdouble), faces, mode=0) == wide
    assert pystm.encode(np.asfortranarray(verts.astype(np.float32)), faces, mode=0) == ref
    assert pystm.encode(verts.astype(np.float32)[:, ::-1][:, ::-1], faces, mode=0) == ref
    half = verts.astype(np.float16)
    assert pystm.encode(half, faces, mode=0) == pystm.encode(half.astype(np.float32), faces,
                                                             mode=0)
    # Nested lists of Python floats are float64.
    assert pystm.encode(verts.tolist(), faces.tolist(), mode=0) == wide


def test_worker_threads_give_the_same_bytes(bone: tuple[np.ndarray, np.ndarray],
                                            bone_stream: bytes) -> None:
    # The write callback may then be called while C threads work.  Compare what
    # decodes (stm.h: the output does not depend on the thread count; libstm 0.1
    # still records the parameter in the stream, so the bytes may differ there).
    verts, faces = bone
    out = io.BytesIO()
    with pystm.Encoder(out, faces, threads=2, **PARAMS) as enc:
        enc.push(verts[:30])
        enc.push(verts[30:])
    assert len(out.getvalue()) == len(bone_stream)
    np.testing.assert_array_equal(pystm.open(out.getvalue())[:], pystm.open(bone_stream)[:])
