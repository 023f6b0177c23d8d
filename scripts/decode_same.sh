#!/usr/bin/env bash
# Issue 18: checks that two builds of the stm tool write the same .stm files and decode
# them to the same bits (for a change meant to make the decoder faster and nothing
# else).  Usage: scripts/decode_same.sh OLD_BUILD_DIR NEW_BUILD_DIR [DATA_DIR]
# For every shared data set (DATA_DIR/NAME/NAME.{obj,pc2}, default ../shared/data) and
# each of the configurations below, the old tool encodes the animation and the new one
# encodes it too: the two files must be byte for byte the same (the encoder's
# error-bounded mode runs the decoder's reconstruction, traj.h).  Then the old tool
# decodes the old file to PC2, the new tool decodes it on one thread and on two: all
# three PC2 files must be the same bytes (every float of every frame, bit for bit).
# The configurations: the default, --target-kg 0.5, --max-error-rel 1e-3, --reorder 1
# and --target-kg 0.5 --reorder 1.
set -euo pipefail
old=$1/tools/stm
new=$2/tools/stm
data=${3:-$(cd "$(dirname "$0")/../.." && pwd)/shared/data}
[ -x "$old" ] && [ -x "$new" ] || { echo "no tools/stm in $1 or $2" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export OPENBLAS_NUM_THREADS=1
configs=("" "--target-kg 0.5" "--max-error-rel 1e-3" "--reorder 1" "--target-kg 0.5 --reorder 1")
n=0
for dir in "$data"/*/; do
  name=$(basename "$dir")
  [ -f "$dir/$name.obj" ] && [ -f "$dir/$name.pc2" ] || continue
  for cfg in "${configs[@]}"; do
    # shellcheck disable=SC2086 # cfg is a list of flags
    "$old" encode --quiet --accept-miss --mesh "$dir/$name.obj" "$dir/$name.pc2" \
        -o "$tmp/old.stm" $cfg >/dev/null
    # shellcheck disable=SC2086
    "$new" encode --quiet --accept-miss --mesh "$dir/$name.obj" "$dir/$name.pc2" \
        -o "$tmp/new.stm" $cfg >/dev/null
    cmp "$tmp/old.stm" "$tmp/new.stm" ||
      { echo "$name [$cfg]: the two builds wrote different files" >&2; exit 1; }
    "$old" decode --quiet "$tmp/old.stm" -o "$tmp/old.pc2" >/dev/null
    "$new" decode --quiet "$tmp/old.stm" -o "$tmp/new.pc2" >/dev/null
    "$new" decode --quiet --threads 2 "$tmp/old.stm" -o "$tmp/new2.pc2" >/dev/null
    cmp "$tmp/old.pc2" "$tmp/new.pc2" ||
      { echo "$name [$cfg]: the decoded frames differ" >&2; exit 1; }
    cmp "$tmp/old.pc2" "$tmp/new2.pc2" ||
      { echo "$name [$cfg]: the decoded frames differ on 2 threads" >&2; exit 1; }
    printf '%-13s %-28s %s %s\n' "$name" "[${cfg:-default}]" \
      "$(stat -c %s "$tmp/old.stm")" "$(cksum < "$tmp/old.pc2" | cut -d' ' -f1)"
    n=$((n + 1))
  done
done
[ "$n" -gt 0 ] || { echo "no data set in $data" >&2; exit 1; }
echo "$n files: the same bytes written, the same frames decoded"
