#!/usr/bin/env python3
"""Where a full decode's time goes (issue 18): a `perf` profile of bench_ab_decode
decoding each file with one build, its libstm samples sorted into five parts, and the
milliseconds of each part from the same run's median full decode.

    python3 bench/decode_split.py BUILD_DIR FILE.stm...

BUILD_DIR is a build folder (its bench/bench_ab_decode and libstm/libstm.so are used;
both "builds" of the A/B are that one library, so the A/B's own ratio is 1 and only its
times and the profile are kept).  Needs `perf` (linux-perf) and permission to record a
process of one's own.  Prints a Markdown table: per file the median full-decode time
(41 repeats), the budget that 1.5 GB/s of float32 output would allow, and each part's
share of libstm's samples and its milliseconds (share x median time, which assumes
that the samples outside libstm, the loader and the kernel, are not the decoder's).

The parts, by function name (libstm/src):
  entropy       the positions' integers: the range decoder and its models
                (payload_traj.c dec_*, counted_model, range_coder), dequantization;
  connectivity  the CONN chunk's cells (coding/conn_*.c: co_*, ct_*, stm__conn_*);
  mesh          the structures the prediction needs: the edge graph, the triangle
                mesh, the traversals (mesh.c, traj_predict.c);
  reconstruct   positions from the decoded bases and coefficients (traj_reconstruct.c,
                the decoder's frame copy);
  other         the rest of libstm (allocation, chunk reads and CRCs, ...).
Not a test: a measurement to quote with its date and machine."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile

PARTS = [
    ("entropy", re.compile(r"dec_sequence|dec_column|ctx_push|stm__rc_dec|cint|"
                           r"traj_read_group|dequantize|dec_int|rc_")),
    ("connectivity", re.compile(r"(^|[^a-z])co_|(^|[^a-z])ct_|conn_")),
    ("mesh", re.compile(r"traversal|graph_|cell_edges|tri_mesh|pg_state")),
    ("reconstruct", re.compile(r"block_|reconstruct|read_frames")),
]


def median_ms(bench: str, so: str, path: str) -> float:
    out = subprocess.run([bench, so, so, "41", path], check=True, capture_output=True,
                         text=True).stdout
    for line in out.splitlines():
        f = line.split()
        if f and f[0] == os.path.basename(path):
            return 0.5 * (float(f[1]) + float(f[2]))
    raise SystemExit(f"decode_split: no timing line for {path} in:\n{out}")


def shares(bench: str, so: str, path: str) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        subprocess.run(["perf", "record", "-q", "-o", data, bench, so, so, "11", path],
                       check=True, capture_output=True)
        rep = subprocess.run(["perf", "report", "-i", data, "--no-children", "--sort",
                              "dso,sym", "--stdio"], check=True, capture_output=True,
                             text=True).stdout
    got = {name: 0.0 for name, _ in PARTS}
    got["other"] = 0.0
    total = 0.0
    for line in rep.splitlines():
        m = re.match(r"\s*([\d.]+)%\s+(\S+)\s+\[\.\]\s+(\S+)", line)
        if not m or "libstm" not in m.group(2):
            continue
        pct, sym = float(m.group(1)), m.group(3)
        total += pct
        for name, rx in PARTS:
            if rx.search(sym):
                got[name] += pct
                break
        else:
            got["other"] += pct
    if total <= 0:
        raise SystemExit(f"decode_split: no libstm samples for {path}")
    return {k: v / total for k, v in got.items()}


def main() -> None:
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    build = sys.argv[1]
    bench = os.path.join(build, "bench", "bench_ab_decode")
    so = os.path.join(build, "libstm", "libstm.so")
    names = [n for n, _ in PARTS] + ["other"]
    print("| file | decode ms | 1.5 GB/s budget ms | " +
          " | ".join(f"{n} % / ms" for n in names) + " |")
    print("|---|---|---|" + "---|" * len(names))
    for path in sys.argv[2:]:
        # The output's size, V x F x 3 floats (bench_ab_decode prints none).
        info = subprocess.run([os.path.join(build, "tools", "stm"), "info", path, "--json"],
                              check=True, capture_output=True, text=True).stdout
        v = int(re.search(r'"vertices": (\d+)', info).group(1))
        f = int(re.search(r'"frames": (\d+)', info).group(1))
        budget = 12.0 * v * f / 1.5e9 * 1e3
        ms = median_ms(bench, so, path)
        sh = shares(bench, so, path)
        print(f"| {os.path.basename(path)} | {ms:.2f} | {budget:.2f} | " +
              " | ".join(f"{100 * sh[n]:.0f} / {sh[n] * ms:.2f}" for n in names) + " |")


if __name__ == "__main__":
    main()
