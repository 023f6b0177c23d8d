#!/usr/bin/env bash
# CONN encoding 4: checks that two builds of the coder write the same streams and
# answer damaged streams alike (for a change meant to leave the format alone, e.g. a
# faster decoder).  Usage: scripts/conn_order_same.sh OLD_stm_tests NEW_stm_tests
# Each binary writes the encoding-4 stream of the shared meshes as given and shuffled
# and of the synthetic meshes of tests/test_conn_order.cpp ("...streams of the shared
# and synthetic meshes are pinned", STM_CONN4_DUMP) into a folder of its own; every
# file is compared byte for byte with cmp.  Then both print the digest of their
# decodes of a few thousand damaged streams ([.digest] case), which must agree.
set -euo pipefail
old=$1
new=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/old" "$tmp/new"
pin="conn_order encoding 4: the streams of the shared and synthetic meshes are pinned"
STM_CONN4_DUMP="$tmp/old" "$old" "$pin" >/dev/null || true
STM_CONN4_DUMP="$tmp/new" "$new" "$pin" >/dev/null || true
n=0
for f in "$tmp"/old/*.bin; do
  b=$(basename "$f")
  cmp "$f" "$tmp/new/$b"
  n=$((n + 1))
done
[ "$n" -gt 0 ] || { echo "no streams written" >&2; exit 1; }
[ "$(ls "$tmp/new" | wc -l)" -eq "$n" ] || { echo "the two builds wrote other streams" >&2; exit 1; }
echo "$n streams byte-identical"
dig="conn_order encoding 4 decoder: digest of its answers to damaged streams"
d_old=$("$old" "$dig" | grep '^damaged streams')
d_new=$("$new" "$dig" | grep '^damaged streams')
echo "old: $d_old"
echo "new: $d_new"
[ "$d_old" = "$d_new" ] || { echo "the decoders answer damaged streams differently" >&2; exit 1; }
echo "same answers to the damaged streams"
