"""The GIL is released while C works: separate readers and encoders run in threads at
once and give the same results as one thread; a shared reader stays consistent."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import pystm


def test_two_threads_decoding_at_once(bone_stream: bytes) -> None:
    expected = pystm.open(bone_stream)[:]
    barrier = threading.Barrier(2)

    def work(seed: int) -> np.ndarray:
        reader = pystm.open(bone_stream)
        rng = np.random.default_rng(seed)
        barrier.wait()
        out = np.empty_like(expected)
        for t in rng.permutation(len(reader)):
            out[t] = reader[int(t)]
        return out

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(work, [1, 2]))
    for got in results:
        np.testing.assert_array_equal(got, expected)


def test_shared_reader_between_threads(bone_stream: bytes) -> None:
    reader = pystm.open(bone_stream)
    expected = reader[:]

    def work(start: int) -> bool:
        return all(np.array_equal(reader[t], expected[t])
                   for t in range(start, len(expected), 3))

    with ThreadPoolExecutor(3) as pool:
        assert all(pool.map(work, [0, 1, 2]))


def test_two_encoders_at_once(bone: tuple[np.ndarray, np.ndarray], bone_stream: bytes) -> None:
    verts, faces = bone
    with ThreadPoolExecutor(2) as pool:
        futures = [pool.submit(pystm.encode, verts, faces, mode=0, block_frames=16, codec=1,
                               omega=0.999) for _ in range(2)]
        results = [f.result() for f in futures]
    assert results[0] == results[1] == bone_stream


def test_decoder_threads_give_the_same_frames() -> None:
    # Reader(threads=N): the decoder's own worker threads (stm_decoder_set_threads)
    # decode the groups of a segment and the frames of a slice in parallel, to the
    # bits of one thread.
    from conftest import load_cut
    frames, faces = load_cut("samba", 40)
    data = pystm.encode(frames, faces, target_kg=0.5)
    one = pystm.open(data)
    assert max(g.num_vertices for g in one.segments[0].groups) < frames.shape[1]
    expected = one[:]
    for threads in (2, 4):
        reader = pystm.open(data, threads=threads)
        np.testing.assert_array_equal(reader[:], expected)
        np.testing.assert_array_equal(reader[5:17], expected[5:17])
        np.testing.assert_array_equal(reader[33], expected[33])
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="threads"):
            pystm.open(data, threads=bad)  # type: ignore[arg-type]
