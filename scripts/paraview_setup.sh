#!/usr/bin/env bash
# Installs what the ParaView plugin (paraview_plugin/, issue #5) needs on Debian 12:
# ParaView 5.11 with its own VTK 9.2 and development files, its Python (pvpython,
# pvbatch), MPI headers (VTK::mpi), and an X server for headless rendering tests.
# Called by scripts/bootstrap.sh when STM_BUILD_PARAVIEW is not OFF; needs root or sudo.
# python3-paraview conflicts with libvtk9-dev: do not install both (docs/paraview.md).
set -euo pipefail

packages=(paraview paraview-dev python3-paraview libopenmpi-dev openmpi-bin
          libdouble-conversion-dev liblz4-dev liblzma-dev libexpat1-dev libutfcpp-dev
          xvfb xauth)
start=$(date +%s)
bash "$(dirname "$0")/ensure_packages.sh" "${packages[@]}"
echo "paraview_setup: packages ready in $(( $(date +%s) - start )) s"
