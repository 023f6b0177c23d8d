"""The package's version is the library's (STM_VERSION_* of stm.h) and the installed
package carries its type information."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import pystm
from conftest import REPO_ROOT


def test_version_matches_header() -> None:
    header = (REPO_ROOT / "libstm" / "include" / "stm.h").read_text()
    parts = [re.search(rf"#define STM_VERSION_{k} (\d+)", header).group(1)  # type: ignore[union-attr]
             for k in ("MAJOR", "MINOR", "PATCH")]
    assert pystm.__version__ == ".".join(parts)
    assert importlib.metadata.version("pystm") == pystm.__version__
    assert pystm._core.version_number() == pystm._core.VERSION_NUMBER


def test_typed_package_files() -> None:
    root = Path(pystm.__file__).parent
    assert (root / "py.typed").is_file()
    assert (root / "_core.pyi").is_file()


def test_parameters_come_from_the_library() -> None:
    params = pystm.parameters()
    for name in ("mode", "block_frames", "w", "gamma_init", "gamma_max", "groups", "omega",
                 "rho", "eta", "lambda", "quant_bits", "threads", "zlib_level"):
        info = params[name]
        assert info.min <= info.default <= info.max
    assert params["omega"].max == 1.0  # stm.h: omega in (0, 1]
    for name in params:
        assert name in (pystm.encode.__doc__ or "")
