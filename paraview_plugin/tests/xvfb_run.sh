#!/usr/bin/env bash
# xvfb-run ARGS..., run again (at most 3 times in all) when the virtual X server was lost
# before the test rendered: pvbatch then aborts with "bad X server connection".  Seen on
# the 2-core VM under load (2026-12-25: paraview_pvbatch_float64 in a fresh-clone CI
# run, shading and fields in a rerun; the same tests pass when run again).  Any other
# failure, and a skip (77), is the test's own and is returned as it is.
log=$(mktemp)
rc=0
for attempt in 1 2 3; do
  xvfb-run "$@" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  if [ "$rc" -ne 0 ] && grep -q "bad X server connection" "$log"; then
    echo "xvfb_run.sh: the virtual X server was lost (attempt $attempt of 3)" >&2
    continue
  fi
  break
done
rm -f "$log"
exit "$rc"
