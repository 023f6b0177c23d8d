#!/usr/bin/env bash
# ABI guard (docs/robustness.md): builds libstm.so with debug information into
# build-abi/, writes its ABI (abidw, public header types only) and compares it with the
# baseline abi/libstm.so.0.abi (abidiff).  Fails on any change but additions:
#  - abidiff exit bit 8 (ABI incompatible change: a removed or changed symbol), or
#  - bit 4 (some ABI change) that remains once added functions and variables are
#    ignored (--no-added-syms) and libabigail's harmless changes (enumerators added to
#    an enum, ...) filtered out, as it does by default: a changed type layout, a
#    changed parameter or return type, a renumbered enumerator...
#  - bits 1 and 2 (abidiff itself failed).
# New functions, new enumerators and new parameter ids pass.  After a deliberate,
# versioned ABI break (SOVERSION bumped), refresh the baseline with
#   scripts/abi_check.sh --update
set -euo pipefail
cd "$(dirname "$0")/.."
baseline=abi/libstm.so.0.abi
bash scripts/ensure_packages.sh abigail-tools

cmake -S . -B build-abi -G Ninja -DCMAKE_BUILD_TYPE=Debug -DSTM_BUILD_STATIC=OFF \
  -DSTM_BUILD_TESTS=OFF -DSTM_BUILD_TOOLS=OFF -DSTM_BUILD_BENCH=OFF \
  -DSTM_BUILD_EXAMPLES=OFF >/dev/null
cmake --build build-abi -j"${STM_JOBS:-2}" --target stm_shared
# The library the soname link points to: a folder that built an older version too
# still holds that version's file.
lib=$(readlink -f build-abi/libstm/libstm.so.0)
current=build-abi/libstm.current.abi
abidw --headers-dir libstm/include --no-corpus-path --out-file "$current" "$lib"

if [ "${1:-}" = "--update" ]; then
  cp "$current" "$baseline"
  echo "abi_check.sh: baseline $baseline updated from $lib"
  exit 0
fi
[ -f "$baseline" ] || { echo "abi_check.sh: no baseline $baseline (run with --update)" >&2; exit 2; }

set +e
abidiff --no-added-syms --headers-dir2 libstm/include "$baseline" "$current" >build-abi/abidiff.txt 2>&1
rc=$?
set -e
if [ $((rc & 3)) -ne 0 ]; then
  cat build-abi/abidiff.txt >&2
  echo "abi_check.sh: abidiff failed (exit $rc)" >&2
  exit 2
fi
if [ $((rc & 12)) -ne 0 ]; then
  cat build-abi/abidiff.txt >&2
  echo "abi_check.sh: ABI change against $baseline (abidiff exit $rc): only additions are allowed" >&2
  echo "  (see docs/robustness.md for how to update the baseline after a deliberate break)" >&2
  exit 1
fi
# Report additions for the record, without failing on them.
abidiff --headers-dir2 libstm/include "$baseline" "$current" | grep -E "Added|added" || true
echo "abi_check.sh: no incompatible ABI change against $baseline"
