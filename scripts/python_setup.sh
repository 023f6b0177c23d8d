#!/usr/bin/env bash
# Installs the Python package the way a user does (`pip install .`, which builds libstm
# and the pybind11 extension with scikit-build-core) into a virtual environment of the
# default python3, build/venv, together with the test tools (pytest, mypy) and the
# optional packages the tests exercise: meshio (pystm.read_pvd) and pyvista with the
# vtk wheel (Reader.to_vtk / to_pyvista; about 600 MB, 30 s on a fresh machine).  Called
# by scripts/bootstrap.sh; run it again after changing bindings/python to refresh the
# installed copy that `ctest` (test python_pytest) exercises.
set -euo pipefail
cd "$(dirname "$0")/.."

venv="${STM_PYTHON_VENV:-build/venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
export PIP_DISABLE_PIP_VERSION_CHECK=1
"$venv/bin/python" -m pip install -q numpy pytest mypy meshio pyvista
"$venv/bin/python" -m pip install -q .
"$venv/bin/python" -c 'import pystm; print("pystm", pystm.__version__, "installed in '"$venv"'")'
