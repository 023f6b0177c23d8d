#!/usr/bin/env bash
# Installs what the ParaView plugin (paraview_plugin/, issue #5) needs on Debian 12:
# ParaView 5.11 with its own VTK 9.2 and development files, its Python (pvpython,
# pvbatch), MPI headers (VTK::mpi), and an X server for headless rendering tests.
# Called by scripts/bootstrap.sh when STM_BUILD_PARAVIEW is not OFF; needs root or sudo.
# python3-paraview conflicts with libvtk9-dev: do not install both (docs/paraview.md).
set -euo pipefail

packages=(paraview paraview-dev python3-paraview libopenmpi-dev
          libdouble-conversion-dev liblz4-dev liblzma-dev libexpat1-dev libutfcpp-dev
          xvfb xauth)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  start=$(date +%s)
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "paraview_setup: installed ${missing[*]} in $(( $(date +%s) - start )) s"
fi
