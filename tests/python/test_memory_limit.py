"""Under an address-space limit pystm encodes or raises a MemoryError and the process
ends: OpenBLAS never retries a failed map of its work buffer for ever, in the calling
thread or in its own threads at exit (issue 19 row 10, pystm/_blas.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from conftest import data_paths

resource = pytest.importorskip("resource")

CHILD = textwrap.dedent("""
    import resource, sys
    limit, threads, obj, pc2 = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    try:
        import pystm
        anim = pystm.formats.load(obj, pc2)
        data = pystm.encode(anim.verts, anim.faces, threads=threads)
        assert pystm.open(data)[:].shape == anim.verts.shape
        print("encoded")
    except MemoryError as e:
        print("MemoryError:", e)
""")


@pytest.mark.skipif(resource.getrlimit(resource.RLIMIT_AS)[1] != resource.RLIM_INFINITY,
                    reason="an address-space limit is already set")
@pytest.mark.parametrize("blas_threads", [None, "1", "4"])
@pytest.mark.parametrize("threads", [1, 4])
@pytest.mark.parametrize("limit_mb", [300, 500, 1000])
def test_encode_ends_under_a_memory_limit(limit_mb: int, threads: int,
                                          blas_threads: str | None) -> None:
    obj, pc2 = data_paths("bone")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")}
    if blas_threads is not None:
        env["OPENBLAS_NUM_THREADS"] = blas_threads
    try:
        run = subprocess.run(
            [sys.executable, "-W", "ignore", "-c", CHILD, str(limit_mb * 1000 * 1024),
             str(threads), str(obj), str(pc2)],
            env=env, capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail(f"still running after 60 s at {limit_mb} MB (OpenBLAS spinning?)")
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines and (lines[-1] == "encoded" or lines[-1].startswith("MemoryError:")), \
        run.stdout + run.stderr
    if limit_mb >= 1000:
        assert lines[-1] == "encoded", run.stdout + run.stderr
