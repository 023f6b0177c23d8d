"""The GIL is released while C works: separate readers and encoders run in threads at
once and give the same results as one thread; a shared reader stays consistent."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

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
