"""Issue 19 row 11: header counts are not trusted for buffers.  A stream whose header
claims 2^30 vertices made reader[:] try to allocate 240 GiB (numpy MemoryError)
before any segment was checked.  Now every segment a read covers is checked before
its result is allocated, so such a stream is CorruptDataError (at open, once libstm
refuses it there, or at the first read), never a MemoryError nor a large allocation;
a legitimately huge result that cannot be allocated is a MemoryError naming its
shape and size."""

from __future__ import annotations

import struct
import subprocess
import sys
import textwrap
import tracemalloc
import zlib
from typing import Any, Callable

import numpy as np
import pytest

import pystm


def _with_vertex_count(data: bytes, num_vertices: int) -> bytes:
    """`data` with the header's vertex count (u32 at byte 20) replaced and the
    header's CRC (its last 4 bytes, over the bytes before them) fixed."""
    header_size = struct.unpack_from("<I", data, 12)[0]
    out = bytearray(data)
    struct.pack_into("<I", out, 20, num_vertices)
    struct.pack_into("<I", out, header_size - 4, zlib.crc32(bytes(out[:header_size - 4])))
    return bytes(out)


@pytest.mark.parametrize("params", [dict(), dict(codec="paper", mode="fixed", block_frames=4),
                                    dict(codec="quantized"),
                                    dict(codec="paper", mode="adaptive")],
                         ids=["trajectory", "paper-fixed", "quantized", "paper-adaptive"])
@pytest.mark.parametrize("claimed", [2**30, 2**20, 65])
def test_vertex_count_the_segments_cannot_hold(sheet: tuple[np.ndarray, np.ndarray],
                                               params: dict[str, Any], claimed: int) -> None:
    verts, faces = sheet
    data = pystm.encode(verts, faces, **params)
    assert struct.unpack_from("<I", data, 20)[0] == verts.shape[1]
    bad = _with_vertex_count(data, claimed)
    tracemalloc.start()
    try:
        try:
            reader = pystm.open(bad)
        except pystm.CorruptDataError:
            return  # refused at open (libstm checks segment 0 against the header)
        reads: dict[str, Callable[[], Any]] = {
            "reader[:]": lambda: reader[:],
            "reader[0]": lambda: reader[0],
            "reader[-1]": lambda: reader[-1],
            "reader[[0, 5]]": lambda: reader[[0, 5]],
            "reader[::2]": lambda: reader[::2],
            "read()": lambda: reader.read(),
            "read(3, 2)": lambda: reader.read(3, 2),
            "next(iter)": lambda: next(iter(reader)),
            "segment_labels(0)": lambda: reader.segment_labels(0),
            "segments": lambda: reader.segments,
        }
        for name, read in reads.items():
            with pytest.raises(pystm.CorruptDataError):
                read()
            # Nothing sized by the claimed count was allocated (numpy's arrays are
            # traced): at most what the stream itself could hold.
            assert tracemalloc.get_traced_memory()[1] < 16 * 2**20, name
        assert reader.num_vertices == claimed  # what the header says, as a fact
    finally:
        tracemalloc.stop()


def test_checks_do_not_change_reads(bone_stream: bytes) -> None:
    # The check reads each segment once per reader; results are the same frames.
    reader = pystm.open(bone_stream)
    full = reader[:]
    again = pystm.open(bone_stream)
    for t in (59, 0, 17, 33):
        np.testing.assert_array_equal(again[t], full[t])
    np.testing.assert_array_equal(again[[3, 40, 41]], full[[3, 40, 41]])
    np.testing.assert_array_equal(again.segment_labels(2), reader.segment_labels(2))


def test_a_result_too_large_to_allocate_is_a_memory_error() -> None:
    # A valid stream of 100,000 vertices, and a fancy index of 20,000 frames: 24 GB,
    # more than the address-space limit of the child process.
    script = textwrap.dedent("""
        import resource, numpy as np, pystm
        data = pystm.encode(np.zeros((2, 100000, 3), np.float32), None, codec="quantized")
        reader = pystm.open(data)
        limit = 4 * 2**30
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        try:
            reader[np.zeros(20000, dtype=np.int64)]
        except MemoryError as e:
            assert isinstance(e, pystm.OutOfMemoryError), type(e)
            assert e.status == 2
            print(e)
        else:
            raise SystemExit("no MemoryError")
        assert reader[1].shape == (100000, 3)  # the reader still works
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "[20000, 100000, 3]" in r.stdout and "GiB" in r.stdout, r.stdout
