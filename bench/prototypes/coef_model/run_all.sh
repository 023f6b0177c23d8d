#!/usr/bin/env bash
# Reproduces bench/prototypes/coef_model/README.md: encodes the shared sets with the
# stm tool of BUILD (default build/; a 0.11.0 build gives model 0's integers), decodes
# them with a copy of that decoder patched to dump every coded integer
# (dump_decoder.patch, applied to a scratch worktree of COMMIT, default 07fcc74: the
# last model-0 library), and prices the variants.  PY needs numba and numpy.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../../.." && pwd)
data=${DATA:-$repo/../shared/data}
PY=${PY:-python3}
COMMIT=${COMMIT:-07fcc74}
work=$(mktemp -d)
git -C "$repo" worktree add -q --detach "$work/src" "$COMMIT"
trap 'git -C "$repo" worktree remove --force "$work/src"; rm -rf "$work"' EXIT
git -C "$work/src" apply "$here/dump_decoder.patch"
cmake -S "$work/src" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DSTM_BUILD_PARAVIEW=OFF -DSTM_BUILD_PYTHON=OFF -DCMAKE_C_FLAGS=-Wno-error > /dev/null
cmake --build "$work/build" -j2 --target stm > /dev/null
cd "$work"
sets="bone chicken cow horse-gallop robot-dance samba vellum-cloth"
for s in $sets; do
    "$work/build/tools/stm" encode --mesh "$data/$s/$s.obj" "$data/$s/$s.pc2" -o "$s.stm" > /dev/null
    STM_DUMP="$s.dump" "$work/build/tools/stm" decode "$s.stm" -o "$s.pc2" > /dev/null
done
dumps=$(for s in $sets; do echo "$s.dump"; done)
for script in combined combined2 combined3 dual signctx; do
    echo "== $script.py"
    $PY "$here/$script.py" $dumps
done
echo "== crossgroup2.py"
$PY "$here/crossgroup2.py" samba.dump horse-gallop.dump
