"""OpenBLAS under a memory limit (issue 19 row 10, docs/robustness.md).

OpenBLAS 0.3.21 (Debian 12's) gives each thread that calls a Level-3 routine, or
``dsymv`` that LAPACK's eigensolver calls, a work buffer (128 MiB on x86_64) that it
maps on the first need and keeps; it retries a failed map for ever.  Its own threads
map theirs as soon as the library is loaded, and the process's exit waits for them.
Under an address-space limit (a finite ``RLIMIT_AS`` or ``RLIMIT_DATA``, or strict
overcommit) pystm therefore

- loads the OpenBLAS that ``pystm._core`` links single-threaded: ``OPENBLAS_NUM_THREADS``
  is 1 for that import only (a larger count the user chose through it,
  ``GOTO_NUM_THREADS`` or ``OMP_NUM_THREADS`` gives a :class:`RuntimeWarning`), and an
  OpenBLAS already loaded keeps its setting;
- maps, before an :class:`~pystm.Encoder` starts, the buffer of each of its threads,
  each after a check that it fits, and gives them back to OpenBLAS's pool: the
  encoder's BLAS calls reuse them.  Room for fewer buffers than ``threads``: fewer
  threads and a :class:`ResourceWarning`; for none: :class:`~pystm.OutOfMemoryError`.
  Encoders that run at once in several Python threads count their threads together.

Without a limit nothing of this happens.
"""

from __future__ import annotations

import ctypes
import mmap
import os
import platform
import warnings
from typing import Optional

try:
    import resource
except ImportError:  # not a POSIX system
    resource = None  # type: ignore[assignment]

from ._errors import OutOfMemoryError

_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
# OpenBLAS's BUFFER_SIZE of a default build (common_x86_64.h, common_arm64.h); after
# the first buffer the size it took is measured.
_BUFFER_GUESS = (32 << 20) if platform.machine() in ("aarch64", "arm64") else (32 << 22)


def memory_is_limited() -> bool:
    """A finite address-space or data limit, or strict overcommit accounting."""
    if resource is None:
        return False
    for which in (resource.RLIMIT_AS, resource.RLIMIT_DATA):
        if resource.getrlimit(which)[0] != resource.RLIM_INFINITY:
            return True
    try:
        with open("/proc/sys/vm/overcommit_memory", "rb") as f:
            return f.read(1) == b"2"
    except OSError:
        return False


def _chosen_count() -> tuple[str, int]:
    """The thread count OpenBLAS would take from the environment (openblas_env.c:
    the first of the variables that is a positive integer), 0 when none is."""
    for name in _THREAD_VARIABLES:
        text = os.environ.get(name, "").strip()
        digits = text[:len(text) - len(text.lstrip("0123456789"))] if text else ""
        if digits and int(digits) > 0:
            return name, int(digits)
    return "", 0


def _import_core_single_threaded() -> None:
    name, count = _chosen_count()
    if count > 1:
        warnings.warn(
            f"{name}={os.environ[name]} replaced by 1 for the OpenBLAS of pystm under this "
            "memory limit: OpenBLAS's own threads hang the process when their work "
            "buffers cannot be mapped", RuntimeWarning, stacklevel=3)
    saved = os.environ.get("OPENBLAS_NUM_THREADS")
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    try:
        from . import _core  # noqa: F401  (OpenBLAS reads the variable as it loads)
    finally:
        if saved is None:
            del os.environ["OPENBLAS_NUM_THREADS"]
        else:
            os.environ["OPENBLAS_NUM_THREADS"] = saved


if memory_is_limited():
    _import_core_single_threaded()


def _openblas() -> Optional[ctypes.CDLL]:
    """The OpenBLAS already loaded for pystm._core, if that is the BLAS in use."""
    try:
        lib = ctypes.CDLL("libopenblas.so.0", mode=getattr(os, "RTLD_NOLOAD", 0))
    except OSError:
        return None
    if not hasattr(lib, "blas_memory_alloc") or not hasattr(lib, "blas_memory_free"):
        return None
    return lib


def _vm_bytes() -> int:
    try:
        with open("/proc/self/statm", "rb") as f:
            return int(f.read().split()[0]) * mmap.PAGESIZE
    except (OSError, ValueError, IndexError):
        return 0


def _room(size: int) -> bool:
    """Room for `size` more bytes of writable private mapping (OpenBLAS's mmap)."""
    try:
        m = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE,
                      prot=mmap.PROT_READ | mmap.PROT_WRITE)
    except (OSError, ValueError, OverflowError):
        return False
    m.close()
    return True


def threads_for_encoder(params: list[tuple[int, float]],
                        threads_id: int) -> list[tuple[int, float]]:
    """The encoder parameters with ``threads`` lowered to the OpenBLAS buffers that
    fit under the memory limit (mapped now); raises OutOfMemoryError when none fits."""
    if not memory_is_limited():
        return params
    lib = _openblas()
    if lib is None:
        return params
    asked = int(next((v for pid, v in params if pid == threads_id), 1))
    want = max(1, asked)
    # A USE_TLS build keeps one pool per thread: only this thread's can be mapped.
    if want > 1 and hasattr(lib, "blas_thread_memory_cleanup"):
        want = 1
    alloc, release = lib.blas_memory_alloc, lib.blas_memory_free
    alloc.restype, alloc.argtypes = ctypes.c_void_p, [ctypes.c_int]
    release.restype, release.argtypes = None, [ctypes.c_void_p]
    size = _BUFFER_GUESS
    held: list[int] = []
    try:
        while len(held) < want and _room(size):
            before = _vm_bytes()
            p = alloc(0)
            if not p:
                break
            held.append(p)
            grown = _vm_bytes() - before
            if before and size < grown < (1 << 32):
                size = grown
    finally:
        for p in held:
            release(p)
    if not held:
        raise OutOfMemoryError(
            f"out of memory: OpenBLAS needs a {size >> 20} MiB work buffer and this "
            "memory limit leaves no room for it", 2)
    if len(held) < asked:
        warnings.warn(
            f"threads={asked} reduced to {len(held)}: this memory limit leaves room for "
            f"{len(held)} of OpenBLAS's {size >> 20} MiB work buffers (one per thread)",
            ResourceWarning, stacklevel=4)
        params = [(pid, float(len(held)) if pid == threads_id else v)
                  for pid, v in params]
    return params
