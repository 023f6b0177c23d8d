#!/usr/bin/env bash
# Encode, decode and `stm info` time and peak memory (RSS) of the `stm` tool on the
# meshes of issue 19 rows 1-4 (bench/meshes/gen_meshes.py: a fan, one large polygon,
# repeated triangles, dense triangles on few vertices) against a grid of as many
# triangles, one run each, single-threaded; the encode in long blocks (the default) and
# in fixed blocks (one vertex group: the whole fan in one traversal).  Writes
# bench/results/meshes.json.  A second tool (an older build) may be given to measure
# both in the same run; each command is stopped after TIMEOUT seconds.
# Usage: bench/run_bench_meshes.sh [STM] [OTHER_STM] [TIMEOUT]   (default build/tools/stm)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
stm=${1:-$here/../build/tools/stm}
other=${2:-}
timeout=${3:-300}
py=${STM_BENCH_PYTHON:-$here/../build/venv/bin/python}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OPENBLAS_NUM_THREADS=1
cases="fan:50000 fan:200000 fan:1000000 polygon:30000 polygon:300000 repeat:150000 dense:100000 grid:200000 grid:1000000"
measure() { # measure OUT_JSON_FIELDS COMMAND...: "seconds, MB" or "timeout"
    if /usr/bin/time -f "%e %M" -o "$work/t" timeout "$timeout" "$@" >/dev/null 2>"$work/err"; then
        awk '{printf "{\"s\": %s, \"peak_mb\": %.1f}", $1, $2 / 1024}' "$work/t"
    else
        printf '{"failed": "%s"}' "$(tail -c 120 "$work/err" | tr -d '"\n' | tr '\\' '/')"
    fi
}
mkdir -p "$here/results"
{
    echo "{\"date\": \"$(date -u +%FT%TZ)\", \"timeout_s\": $timeout, \"results\": ["
    first=1
    for c in $cases; do
        kind=${c%%:*}; n=${c#*:}
        "$py" "$here/meshes/gen_meshes.py" "$kind" "$n" "$work/m" >&2
        for tool in "$stm" $other; do
            for mode in long fixed; do
                [ $first = 1 ] || echo ","
                first=0
                enc=$(measure "$tool" encode --mesh "$work/m.obj" "$work/m.pc2" -o "$work/m.stm" \
                      --mode "$mode" -q)
                if [ -f "$work/m.stm" ]; then
                    dec=$(measure "$tool" decode "$work/m.stm" -o "$work/back.pc2")
                    inf=$(measure "$tool" info "$work/m.stm")
                    bytes=$(stat -c %s "$work/m.stm")
                else
                    dec='null'; inf='null'; bytes=0
                fi
                printf '  {"mesh": "%s", "n": %s, "tool": "%s", "mode": "%s", "bytes": %s, "encode": %s, "decode": %s, "info": %s}' \
                    "$kind" "$n" "$tool" "$mode" "$bytes" "$enc" "$dec" "$inf"
                rm -f "$work/m.stm" "$work/back.pc2"
            done
        done
    done
    echo; echo "]}"
} > "$here/results/meshes.json"
cat "$here/results/meshes.json"
