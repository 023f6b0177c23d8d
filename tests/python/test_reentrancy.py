"""Issue 19 row 9: a file-like output whose write() calls the Encoder's own methods
never deadlocks.  Queries work from inside write() and return consistent counts; push,
finish and close from there raise BadStateError and the running call fails too; an
exception raised by write() (KeyboardInterrupt included) propagates and leaves the
encoder failed; a Ctrl-C interrupts an encode whose write() blocks."""

from __future__ import annotations

import faulthandler
import fcntl
import io
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Optional

import numpy as np
import pytest

import pystm

PARAMS = dict(mode=0, block_frames=8, codec=1)  # several segments, so several writes


@pytest.fixture(autouse=True)
def watchdog() -> Iterator[None]:
    # A deadlock here would hang the whole run: turn it into a failure with the
    # stacks of every thread instead.
    faulthandler.dump_traceback_later(120, exit=True, file=sys.__stderr__)
    yield
    faulthandler.cancel_dump_traceback_later()


class Recorder(io.BytesIO):
    """A BytesIO whose write() runs `hook(self)` first (once `enc` is set)."""

    def __init__(self, hook: Callable[["Recorder"], None]) -> None:
        super().__init__()
        self.enc: Optional[pystm.Encoder] = None
        self.hook = hook
        self.calls = 0
        self.errors: list[BaseException] = []

    def write(self, b: Any) -> int:
        self.calls += 1
        if self.enc is not None:
            self.hook(self)
        return super().write(b)


def test_progress_report_from_write_does_not_deadlock() -> None:
    # The reproduction, in a child process so that a regression fails after a
    # timeout instead of hanging: a write() that prints the encoder's progress.
    script = textwrap.dedent("""
        import io, numpy as np, pystm
        verts = np.random.default_rng(0).random((20, 30, 3))
        class Progress(io.BytesIO):
            enc = None
            def write(self, b):
                if self.enc is not None:
                    print("progress", self.enc.bytes_written, self.enc.frames_pushed,
                          self.enc.num_vertices)
                return super().write(b)
        out = Progress()
        enc = pystm.Encoder(out, None, num_vertices=30, mode=0, block_frames=4, codec=1)
        out.enc = enc
        enc.push(verts)
        total = enc.finish()
        enc.close()
        assert total == len(out.getvalue()) == enc.bytes_written
        print("done", total)
    """)
    # (Before the fix it hung at the first query, deaf to SIGINT; the timeout kills it
    # before the watchdog below fires.)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.split("\n")
    assert sum(line.startswith("progress") for line in lines) >= 5
    assert any(line.startswith("done") for line in lines)


def test_queries_inside_write_are_consistent(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    verts, faces = sheet
    seen: list[tuple[int, int, int, Optional[int]]] = []

    def hook(out: Recorder) -> None:
        assert out.enc is not None
        seen.append((out.enc.bytes_written, len(out.getvalue()), out.enc.frames_pushed,
                     out.enc.num_vertices))

    out = Recorder(hook)
    enc = pystm.Encoder(out, faces, **PARAMS)
    out.enc = enc
    enc.push(verts[:5])
    enc.push(verts[5:])
    total = enc.finish()
    # bytes_written inside write() is what the output accepted before that call.
    assert seen and all(b == n for b, n, _, _ in seen)
    # frames_pushed never decreases and never exceeds what was pushed.
    frames = [f for _, _, f, _ in seen]
    assert frames == sorted(frames) and frames[-1] == len(verts)
    assert all(v == verts.shape[1] for _, _, _, v in seen)
    assert total == enc.bytes_written == len(out.getvalue())
    enc.close()
    # Nothing changed in the stream.
    assert out.getvalue() == pystm.encode(verts, faces, **PARAMS)


def test_queries_inside_write_during_open(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    # Without num_vertices the output opens at the first push: its header goes
    # through write() from inside that push, when the encoder is already known.
    verts, faces = sheet
    seen: list[tuple[int, int, Optional[int]]] = []

    def hook(out: Recorder) -> None:
        assert out.enc is not None
        seen.append((out.enc.bytes_written, out.enc.frames_pushed, out.enc.num_vertices))

    out = Recorder(hook)
    enc = pystm.Encoder(out, faces, **PARAMS)
    out.enc = enc
    enc.push(verts)
    enc.finish()
    enc.close()
    assert seen[0] == (0, 0, verts.shape[1])


def _reenter(method: str, frames: np.ndarray, swallow: bool) -> Callable[[Recorder], None]:
    def hook(out: Recorder) -> None:
        assert out.enc is not None
        if out.errors:
            return
        args = (frames,) if method == "push" else ()
        try:
            getattr(out.enc, method)(*args)
        except BaseException as e:
            out.errors.append(e)
            if not swallow:
                raise
        else:
            out.errors.append(AssertionError(f"{method} inside write() was allowed"))
    return hook


@pytest.mark.parametrize("method", ["push", "finish", "close", "abort"])
@pytest.mark.parametrize("swallow", [False, True])
@pytest.mark.parametrize("opened_early", [False, True])
def test_mutating_calls_inside_write_fail_cleanly(sheet: tuple[np.ndarray, np.ndarray],
                                                  method: str, swallow: bool,
                                                  opened_early: bool) -> None:
    verts, faces = sheet
    out = Recorder(_reenter(method, verts[:1], swallow))
    if opened_early:
        # The output is open: the first write() with `enc` set is a segment's.
        enc = pystm.Encoder(out, faces, num_vertices=verts.shape[1], **PARAMS)
    else:
        enc = pystm.Encoder(out, faces, **PARAMS)  # opens (writes) at the first push
    out.enc = enc
    with pytest.raises(pystm.BadStateError, match=r"inside the output's write\(\)") as outer:
        enc.push(verts)
        enc.finish()
    inner = out.errors[0]
    assert isinstance(inner, pystm.BadStateError) and inner.status == 7
    assert "called from inside the output's write()" in str(inner)
    if not swallow:
        assert outer.value is inner  # the very exception write() raised
    # The encoder is failed (never used after free, never finishing a bad stream).
    with pytest.raises(pystm.BadStateError):
        enc.push(verts[:1])
    with pytest.raises(pystm.BadStateError):
        enc.finish()
    assert enc.bytes_written == len(out.getvalue())
    enc.close()
    enc.close()


@pytest.mark.parametrize("exc", [OSError(28, "No space left on device"),
                                 ValueError("bad sink"), KeyboardInterrupt()])
def test_exception_from_write_propagates_and_fails(tmp_path: Path,
                                                   sheet: tuple[np.ndarray, np.ndarray],
                                                   exc: BaseException) -> None:
    verts, faces = sheet

    class Failing(io.BytesIO):
        armed = False

        def write(self, b: Any) -> int:
            if self.armed:
                raise exc
            return super().write(b)

    # Raised while a segment is written (inside push or finish), in a with block.
    out = Failing()
    with pytest.raises(type(exc)) as info:
        with pystm.Encoder(out, faces, num_vertices=verts.shape[1], **PARAMS) as enc:
            out.armed = True
            enc.push(verts)
    assert info.value is exc  # as is, not wrapped
    with pytest.raises(pystm.BadStateError):
        enc.push(verts[:1])
    with pytest.raises(pystm.BadStateError):
        enc.finish()
    # Only what write() accepted is in the output (the header and the connectivity),
    # and nothing else was created anywhere.
    assert 0 < enc.bytes_written == len(out.getvalue())
    with pystm.open(out.getvalue()) as partial:  # a prefix: truncated, no frame
        assert partial.is_truncated and len(partial) == 0
    assert list(tmp_path.iterdir()) == []

    # Raised by the header's write, when the first push opens the output.
    out = Failing()
    out.armed = True
    enc = pystm.Encoder(out, faces, **PARAMS)
    with pytest.raises(type(exc)) as info:
        enc.push(verts)
    assert info.value is exc
    for call in (lambda: enc.push(verts), enc.finish):  # failed, not retried
        with pytest.raises(pystm.BadStateError, match="opening the output failed"):
            call()
    assert enc.bytes_written == 0 and out.getvalue() == b""
    enc.close()

    # Raised at the construction (num_vertices given: the output opens at once).
    with pytest.raises(type(exc)) as info:
        pystm.Encoder(out, faces, num_vertices=verts.shape[1], **PARAMS)
    assert info.value is exc


def test_sigint_from_inside_write_interrupts(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    # A Ctrl-C arriving while write() runs (here: sent by write() itself).
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT is not Python's default handler here")
    verts, faces = sheet

    sent: list[int] = []

    def hook(out: Recorder) -> None:
        if not sent:  # the first segment's first write
            sent.append(out.calls)
            os.kill(os.getpid(), signal.SIGINT)

    out = Recorder(hook)
    enc = pystm.Encoder(out, faces, num_vertices=verts.shape[1], **PARAMS)
    out.enc = enc
    with pytest.raises(KeyboardInterrupt):
        enc.push(verts)
        enc.finish()
    with pytest.raises(pystm.BadStateError):
        enc.finish()
    enc.close()


def test_ctrl_c_interrupts_a_blocked_write(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    # The output is a pipe nobody reads: its write() blocks (a C function, outside
    # Python code).  SIGINT must still end the encode with KeyboardInterrupt.
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT is not Python's default handler here")
    verts, faces = sheet
    verts = np.concatenate([verts] * 8)  # more bytes than a small pipe holds
    rfd, wfd = os.pipe()
    try:
        fcntl.fcntl(wfd, getattr(fcntl, "F_SETPIPE_SZ", 1031), 4096)
    except OSError:
        pass
    main = threading.main_thread().ident
    assert main is not None

    def interrupt_when_full() -> None:
        # Wait until the pipe holds bytes and stops filling: the writer is blocked.
        import array
        import termios
        last, since = -1, time.monotonic()
        deadline = since + 30
        while time.monotonic() < deadline:
            buf = array.array("i", [0])
            fcntl.ioctl(rfd, termios.FIONREAD, buf)
            if buf[0] != last:
                last, since = buf[0], time.monotonic()
            elif last > 0 and time.monotonic() - since > 0.3:
                break
            time.sleep(0.01)
        signal.pthread_kill(main, signal.SIGINT)

    sink = os.fdopen(wfd, "wb", buffering=0)
    try:
        enc = pystm.Encoder(sink, faces, num_vertices=verts.shape[1], **PARAMS)
        helper = threading.Thread(target=interrupt_when_full)
        helper.start()
        try:
            with pytest.raises(KeyboardInterrupt):
                enc.push(verts)
                enc.finish()
        finally:
            helper.join()
        with pytest.raises(pystm.BadStateError):
            enc.finish()
        enc.close()
    finally:
        sink.close()
        os.close(rfd)


def test_queries_from_another_thread_never_block(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    # write() waits for another thread's query: if the query waited for the running
    # push (the encoder's lock), neither would go on.
    verts, faces = sheet
    answered = threading.Event()
    got: list[tuple[int, int]] = []

    def hook(out: Recorder) -> None:
        if not answered.is_set() and out.enc is not None:
            enc = out.enc

            def query() -> None:
                got.append((enc.bytes_written, enc.frames_pushed))
                answered.set()

            threading.Thread(target=query).start()
            assert answered.wait(20), "a query from another thread blocked"

    out = Recorder(hook)
    enc = pystm.Encoder(out, faces, num_vertices=verts.shape[1], **PARAMS)
    out.enc = enc
    enc.push(verts)
    enc.finish()
    enc.close()
    assert answered.is_set() and got[0][0] <= len(out.getvalue())


def test_queries_after_finish_and_close(sheet: tuple[np.ndarray, np.ndarray]) -> None:
    # After finish and close the queries keep the final counts; push and finish are
    # BadStateError; close and abort may be repeated.
    verts, faces = sheet
    out = io.BytesIO()
    enc = pystm.Encoder(out, faces, **PARAMS)
    enc.push(verts)
    total = enc.finish()
    assert (enc.frames_pushed, enc.bytes_written) == (len(verts), total)
    enc.close()
    assert (enc.frames_pushed, enc.bytes_written, enc.num_vertices) == \
        (len(verts), total, verts.shape[1])
    for call in (lambda: enc.push(verts[:1]), enc.finish):
        with pytest.raises(pystm.BadStateError):
            call()
    enc.close()
    enc.abort()

    # Closed before finishing: the counts at the close, the stream abandoned.
    enc = pystm.Encoder(io.BytesIO(), faces, **PARAMS)
    enc.push(verts[:3])
    enc.close()
    assert enc.frames_pushed == 3
    with pytest.raises(pystm.BadStateError):
        enc.finish()
