"""The README's Python example runs as printed (from the repository root)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import REPO_ROOT


def test_readme_example_runs() -> None:
    if not (REPO_ROOT.parent / "shared" / "data" / "bone" / "bone.pc2").is_file():
        pytest.skip("the example reads ../shared/data/bone, absent here")
    readme = (REPO_ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    assert blocks, "README.md has no python example"
    r = subprocess.run([sys.executable, "-c", blocks[0]], cwd=REPO_ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "bpvf" in r.stdout and "KG error" in r.stdout and "(754, 3)" in r.stdout
