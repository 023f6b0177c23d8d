#!/usr/bin/env bash
# Every symbol the shared library exports must carry the stm_ prefix (hidden
# visibility by default; STM_API marks the public functions).
# Usage: check_exports.sh LIBSTM.so
set -euo pipefail
lib=$1
syms=$(nm -D --defined-only "$lib" | awk '{print $3}' | grep -v '^$')
bad=$(printf '%s\n' "$syms" | grep -v '^stm_' || true)
count=$(printf '%s\n' "$syms" | grep -c '^stm_' || true)
if [ -n "$bad" ]; then
  echo "symbols without the stm_ prefix exported by $lib:"
  printf '%s\n' "$bad"
  exit 1
fi
# Internal helpers (stm__*) must stay hidden too.
if printf '%s\n' "$syms" | grep -q '^stm__'; then
  echo "internal stm__ symbols are exported by $lib"
  exit 1
fi
if [ "$count" -lt 30 ]; then
  echo "only $count stm_ symbols exported by $lib: the API is missing"
  exit 1
fi
echo "$count exported symbols, all stm_-prefixed"
