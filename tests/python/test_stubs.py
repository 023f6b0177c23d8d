"""The type stubs match the module (mypy's stubtest) and the package type-checks
under mypy --strict.  Skipped when mypy is not installed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def _run(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    pytest.importorskip("mypy")
    # Run outside the repository so that the installed package is what is checked
    # (and mypy's cache lands in the temporary folder).
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_stubtest(tmp_path: Path) -> None:
    r = _run(tmp_path, "mypy.stubtest", "pystm", "--allowlist", str(HERE / "stubtest_allowlist.txt"))
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_strict(tmp_path: Path) -> None:
    r = _run(tmp_path, "mypy", "--strict", "--no-incremental", "-p", "pystm")
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_public_name_is_documented() -> None:
    import inspect
    import typing

    import pystm

    missing = []
    for mod in (pystm, pystm.metrics, pystm.formats):
        for name in mod.__all__:
            obj = getattr(mod, name)
            if typing.get_origin(obj) is not None:
                continue  # a type alias such as CellsLike (documented in docs/python.md)
            if name.startswith("__") or not (inspect.isclass(obj) or callable(obj)
                                             or inspect.ismodule(obj)):
                continue
            if not inspect.getdoc(obj):
                missing.append(f"{mod.__name__}.{name}")
            if inspect.isclass(obj):
                for attr, value in vars(obj).items():
                    if attr.startswith("_") or not (callable(value) or isinstance(value, property)):
                        continue
                    if not inspect.getdoc(value):
                        missing.append(f"{mod.__name__}.{name}.{attr}")
    assert not missing, missing
