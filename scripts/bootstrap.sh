#!/usr/bin/env bash
# The README's first command: installs what libstm needs on Debian 12, builds
# everything into build/, and runs the quickstart on a generated animation.
# Needs root (or sudo) for apt-get.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake ninja-build gcc g++ make pkg-config python3
          liblapacke-dev libopenblas-dev zlib1g-dev catch2 libgfortran-12-dev binutils
          python3-venv python3-dev)  # python3-venv, python3-dev: pystm (issue #4)
bash scripts/ensure_packages.sh "${packages[@]}"

# --- ParaView plugin (issue #5): ParaView's Debian packages, then the plugin is built
# and tested too.  STM_BUILD_PARAVIEW=OFF bash scripts/bootstrap.sh skips both.
paraview="${STM_BUILD_PARAVIEW:-ON}"
[ "$paraview" = OFF ] || bash scripts/paraview_setup.sh
# --- end ParaView plugin ---

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSTM_WERROR=ON -DSTM_BUILD_PARAVIEW="$paraview"
cmake --build build
(cd build && ./examples/stm_quickstart quickstart.stm)
# Python package (issue #4): pip install . into build/venv, for ctest's python_pytest.
bash scripts/python_setup.sh
