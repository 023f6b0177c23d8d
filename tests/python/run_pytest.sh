#!/usr/bin/env bash
# ctest driver of the Python tests: runs pytest with the virtual environment made by
# scripts/python_setup.sh.  Exit 77 (ctest: skipped) when that environment is absent.
# Usage: run_pytest.sh VENV SHARED_DATA_DIR
set -euo pipefail
venv="$1"
export STM_SHARED_DATA_DIR="$2"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import pystm' 2>/dev/null; then
  echo "skipped: no virtual environment with pystm at $venv (run scripts/python_setup.sh)"
  exit 77
fi
cd "$(dirname "$0")/../.."
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/python
