#!/usr/bin/env bash
# Installs the Debian packages named on the command line that are missing (apt-get
# through sudo when not root).  Used by scripts/bootstrap.sh (the build's packages),
# scripts/paraview_setup.sh (ParaView's) and the CI scripts for their own tools
# (clang-14 and libclang-rt-14-dev for scripts/fuzz.sh, valgrind for
# scripts/sanitize.sh, abigail-tools for scripts/abi_check.sh), so that the README's
# setup stays lean.
set -euo pipefail
missing=()
for p in "$@"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  echo "installing ${missing[*]}"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
