"""Random access: frames, slices (with steps), negative and fancy indices, iteration
and range reads equal the full decode bit for bit; stream facts are exposed."""

from __future__ import annotations

import gc

import numpy as np
import pytest

import pystm


@pytest.fixture(scope="module")
def full(bone_stream: bytes) -> np.ndarray:
    return pystm.open(bone_stream)[:]


def test_single_frames_equal_full_decode(bone_stream: bytes, full: np.ndarray) -> None:
    reader = pystm.open(bone_stream)
    for t in [0, 1, 15, 16, 17, 33, 59, 5, 40, 0]:  # jumps across segments
        frame = reader[t]
        assert frame.shape == (reader.num_vertices, 3) and frame.dtype == np.float32
        assert frame.flags.c_contiguous and frame.flags.writeable
        np.testing.assert_array_equal(frame, full[t])
    np.testing.assert_array_equal(reader[-1], full[-1])
    np.testing.assert_array_equal(reader[-60], full[0])


@pytest.mark.parametrize("key", [slice(None), slice(3, 40), slice(10, 50, 7),
                                 slice(None, None, -1), slice(-5, None), slice(50, 10, -3),
                                 slice(20, 20), slice(100, 200)])
def test_slices_equal_full_decode(bone_stream: bytes, full: np.ndarray, key: slice) -> None:
    got = pystm.open(bone_stream)[key]
    assert got.dtype == np.float32 and got.ndim == 3
    np.testing.assert_array_equal(got, full[key])


def test_index_sequences_and_ranges(bone_stream: bytes, full: np.ndarray) -> None:
    reader = pystm.open(bone_stream)
    idx = [5, 6, 7, 30, 2, -1]
    np.testing.assert_array_equal(reader[idx], full[idx])
    np.testing.assert_array_equal(reader[np.array([59, 0])], full[[59, 0]])
    np.testing.assert_array_equal(reader.read(10, 20), full[10:30])
    np.testing.assert_array_equal(reader.read(), full)


def test_iteration_equals_full_decode(bone_stream: bytes, full: np.ndarray) -> None:
    frames = list(pystm.open(bone_stream))
    assert len(frames) == len(full)
    np.testing.assert_array_equal(np.stack(frames), full)


def test_index_errors(bone_stream: bytes) -> None:
    reader = pystm.open(bone_stream)
    for bad in (60, -61, 10**12):
        with pytest.raises(IndexError):
            reader[bad]
    with pytest.raises(IndexError):
        reader[[0, 60]]
    with pytest.raises(TypeError):
        reader[1.5]  # type: ignore[index]
    with pytest.raises(IndexError):
        reader.read(50, 20)


def test_stream_facts(bone_stream: bytes, bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    reader = pystm.open(bone_stream)
    assert len(reader) == reader.num_frames == 60
    assert reader.num_vertices == verts.shape[1]
    np.testing.assert_array_equal(reader.faces, faces)
    assert reader.faces.dtype == np.uint32
    assert reader.cells.offsets[-1] == faces.size
    np.testing.assert_array_equal(reader.times, np.arange(60.0))
    assert not reader.is_truncated
    # Every segment records its error figures since format 1.2, the paper's codec's
    # too.  The paper's codec writes CONN encoding 1 (zlib), so format 1.6 (0.9.0),
    # below the newest, pystm.FORMAT_VERSION (1.8: codec 3's model 1, 0.12.0).
    assert reader.format_version == (1, 6) and pystm.FORMAT_VERSION == (1, 8)
    assert 0 < reader.connectivity_bytes < len(bone_stream)
    assert reader.connectivity_encoding == 1  # the paper's codec deflates the cells
    assert reader.params["block_frames"] == 16 and reader.params["omega"] == 0.999


def test_segments_and_labels(bone_stream: bytes) -> None:
    reader = pystm.open(bone_stream)
    segs = reader.segments
    assert [s.first_frame for s in segs] == [0, 16, 32, 48]
    assert [s.num_frames for s in segs] == [16, 16, 16, 12]
    assert sum(s.num_frames for s in segs) == len(reader)
    assert segs[1].frames == range(16, 32)
    for s in segs:
        assert s.case == 0 and s.bytes > 0 and len(s.groups) >= 1
        assert all(g.num_vertices > 0 and g.num_components >= 0 for g in s.groups)
        labels = reader.segment_labels(s.index)
        assert labels.dtype == np.uint32 and labels.shape == (reader.num_vertices,)
        assert labels.max() < len(s.groups)
    assert sum(s.bytes for s in segs) < len(bone_stream)
    np.testing.assert_array_equal(reader.segment_labels(-1), reader.segment_labels(3))
    with pytest.raises(IndexError):
        reader.segment_labels(4)


def test_open_from_path_and_buffers(tmp_path, bone_stream: bytes, full: np.ndarray) -> None:
    path = tmp_path / "x.stm"
    path.write_bytes(bone_stream)
    for source in (path, str(path), bytearray(bone_stream), memoryview(bone_stream)):
        with pystm.open(source) as reader:
            np.testing.assert_array_equal(reader[7], full[7])
    with path.open("rb") as f, pystm.open(f) as reader:
        np.testing.assert_array_equal(reader[7], full[7])
    with pytest.raises(TypeError):
        pystm.open(12)  # type: ignore[arg-type]


def test_reader_keeps_bytes_alive(bone: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = bone
    reader = pystm.open(pystm.encode(verts, faces, mode=0))  # only the reader holds it
    gc.collect()
    junk = [bytes(1000) for _ in range(1000)]  # reuse freed memory if it was freed
    assert reader[:].shape == verts.shape
    del junk


def test_close(bone_stream: bytes) -> None:
    with pystm.open(bone_stream) as reader:
        reader[0]
    assert reader.closed
    with pytest.raises(pystm.BadStateError):
        reader[0]
    reader.close()  # twice is fine
    assert "closed" in repr(reader)


def test_closed_reader_answers_nothing(bone_stream: bytes) -> None:
    # Issue 19 row 12: after close(), len() said 60, segments [] and segment_labels
    # IndexError.  Every query but `closed` is BadStateError now, including what the
    # reader had cached (the frame count, the segments).
    reader = pystm.open(bone_stream)
    assert len(reader.segments) == 4  # cached before the close
    frames = iter(reader)
    next(frames)
    reader.close()
    calls = {
        "len": lambda: len(reader),
        "num_frames": lambda: reader.num_frames,
        "reader[0]": lambda: reader[0],
        "reader[99]": lambda: reader[99],  # not IndexError: closed comes first
        "reader[:]": lambda: reader[:],
        "reader[[0, 1]]": lambda: reader[[0, 1]],
        "reader[::2]": lambda: reader[::2],
        "iter": lambda: iter(reader),
        "next": lambda: next(frames),
        "read": lambda: reader.read(),
        "num_vertices": lambda: reader.num_vertices,
        "times": lambda: reader.times,
        "cells": lambda: reader.cells,
        "faces": lambda: reader.faces,
        "segments": lambda: reader.segments,
        "segment_labels(0)": lambda: reader.segment_labels(0),
        "segment_labels(9)": lambda: reader.segment_labels(9),
        "params": lambda: reader.params,
        "is_truncated": lambda: reader.is_truncated,
        "format_version": lambda: reader.format_version,
        "connectivity_bytes": lambda: reader.connectivity_bytes,
        "connectivity_encoding": lambda: reader.connectivity_encoding,
    }
    for name, call in calls.items():
        with pytest.raises(pystm.BadStateError, match="closed") as info:
            call()
        assert info.value.status == 7, name
    assert reader.closed and "closed" in repr(reader)
    reader.close()


@pytest.mark.parametrize("key", [
    [], (), np.array([], dtype=np.int64), np.array([], dtype=np.uint64), [3, 1], [5],
    [-1, 0, -60], [7, 7, 7], np.array([59, 0, 30], dtype=np.uint32),
    np.array([[0, 1], [2, 59]]), np.arange(60) % 3 == 0, np.zeros(60, dtype=bool),
    slice(None, None, 2), slice(5, 5), slice(5, 3), slice(-3, None), slice(None, None, -7),
    slice(-100, 100), np.int64(-2), np.uint8(7), np.array(7), 59,
], ids=repr)
def test_indexing_as_numpy(bone_stream: bytes, full: np.ndarray, key: object) -> None:
    # Issue 19 row 12: reader[[]] was TypeError.  The frames are indexed as numpy
    # indexes an array's first axis.  A tuple is refused: numpy reads it as one index
    # per axis (reader[t, v] would be a vertex), not as a list of frames.
    reader = pystm.open(bone_stream)
    if isinstance(key, tuple):
        with pytest.raises(TypeError, match="multi-axis"):
            reader[key]  # type: ignore[index]
        return
    got = reader[key]  # type: ignore[index]
    want = full[key]  # type: ignore[index]
    assert got.dtype == np.float32 and got.shape == want.shape
    assert got.flags.c_contiguous
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("key", [60, -61, 10**12, -(10**12), [60], [0, -61],
                                 np.array([1, 60]), np.array([2**63], dtype=np.uint64),
                                 np.ones(59, dtype=bool), np.ones(61, dtype=bool)], ids=repr)
def test_index_out_of_range_as_numpy(bone_stream: bytes, full: np.ndarray, key: object) -> None:
    reader = pystm.open(bone_stream)
    with pytest.raises(IndexError):
        full[key]  # type: ignore[index]
    with pytest.raises(IndexError):
        reader[key]  # type: ignore[index]


@pytest.mark.parametrize("key", [1.5, [1.5], np.array([0.0]), "a", None, True,
                                 (1, 2), [[0, 1], [2]]], ids=repr)
def test_index_type_errors(bone_stream: bytes, key: object) -> None:
    # Floats, strings, None, booleans as scalars, several axes, ragged lists.
    with pytest.raises((TypeError, ValueError)):
        pystm.open(bone_stream)[key]  # type: ignore[index]


def test_reordered_file_back_in_input_order() -> None:
    # reorder=2 (STM_PARAM_REORDER): the file's vertices are a permutation of the
    # input's, with the ids kept; to_input_order puts frames back, every coordinate
    # within the bound.
    from conftest import load_cut
    verts, faces = load_cut("robot-dance", 20)
    for reorder in (0, 1, 2):
        r = pystm.open(pystm.encode(verts, faces, reorder=reorder, max_error=1e-3))
        # A triangle mesh: the order-keeping traversal coder, or the traversal coder
        # once the file has its own order.
        assert r.connectivity_encoding == (4 if reorder == 0 else 3)
        frames = r[:]
        if reorder == 1:
            assert r.original_point_ids is None
            with pytest.raises(ValueError, match="reorder=1"):
                r.to_input_order(frames)
            continue
        ids = r.original_point_ids
        if reorder == 0:
            assert ids is None
        else:
            assert ids is not None and ids.dtype == np.uint32
            assert np.array_equal(np.sort(ids), np.arange(verts.shape[1]))
            assert not np.array_equal(ids, np.arange(verts.shape[1]))
        back = r.to_input_order(frames)
        assert np.abs(back - verts).max() <= 1e-3 * (1 + 1e-6)
        np.testing.assert_array_equal(r.to_input_order(frames[7]), back[7])
        with pytest.raises(ValueError, match="expected"):
            r.to_input_order(frames[:, :5])
