"""Writes bench_core's results (bench/results/core*.json, from bench/run_bench_core.sh)
into docs/benchmarks-core.md: each run's main table and its decode table, in the order
the document gives them, each after the paragraph that names its JSON file.  Everything
else in the document is left as it is (the prose quoting figures is written by hand
from these tables).

Usage: python3 bench/core_tables.py [RESULTS_DIR] [DOC]
"""
import json
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
RUNS = ["core.json", "core-kg05.json", "core-paper-fixed.json", "core-adaptive.json",
        "core-reorder.json", "core-kg05-reorder.json"]


def main_table(d):
    out = ["| data | V | F | bytes | bpvf | KG % | STED | normals mean / p95 ° | enc s | "
           "enc MB/s | dec MB/s | cold ms | warm ms | info ms | info / dec | peak MB | "
           "x buffer |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in d["results"]:
        xb = r["encoder_peak_bytes"] / (r["block_bytes"] + r["connectivity_bytes"])
        out.append("| %s | %d | %d | %d | %.2f | %.3f | %.4f | %.2f / %.2f | %.2f | %.1f | "
                   "%.1f | %.3f | %.4f | %.3f | %.3f | %.2f | %.2f |" % (
                       r["data"], r["vertices"], r["frames"], r["bytes"], r["bpvf"],
                       r["kg_percent"], r["sted"], r["normal_mean_deg"], r["normal_p95_deg"],
                       r["encode_s"], r["encode_mb_s"], r["decode_mb_s"], r["frame_cold_ms"],
                       r["frame_warm_ms"], r["info_ms"], r["info_over_decode"],
                       r["encoder_peak_bytes"] / 1e6, xb))
    return out


def dec_table(d):
    out = ["| data | dec MB/s, 1 thread | 2 threads | memcpy MB/s | decode / memcpy | "
           "decode to PC2 ms | raw write ms | PC2 / raw | PC2 ms, 2 threads | "
           "PC2 2 threads / raw |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in d["results"]:
        t2 = r.get("decode_to_pc2_2_threads_ms")
        out.append("| %s | %.1f | %.1f | %.0f | %.3f | %.2f | %.2f | %.2f | %s | %s |" % (
            r["data"], r["decode_mb_s"], r["decode_2_threads_mb_s"], r["memcpy_mb_s"],
            r["decode_mb_s"] / r["memcpy_mb_s"], r["decode_to_pc2_ms"], r["raw_write_ms"],
            r["decode_to_pc2_ms"] / r["raw_write_ms"],
            "%.2f" % t2 if t2 is not None else "-",
            "%.2f" % (t2 / r["raw_write_ms"]) if t2 is not None else "-"))
    return out


def replace_tables(lines, start, tables):
    """Replaces the next len(tables) tables at or after line `start`; returns the line
    after the last one."""
    i = start
    for t in tables:
        while i < len(lines) and not lines[i].startswith("| data |"):
            i += 1
        if i == len(lines):
            sys.exit("docs: fewer tables than expected after line %d" % (start + 1))
        j = i
        while j < len(lines) and lines[j].startswith("|"):
            j += 1
        lines[i:j] = t
        i += len(t)
    return i


def main():
    results = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "results")
    doc = sys.argv[2] if len(sys.argv) > 2 else os.path.join(HERE, "..", "docs",
                                                            "benchmarks-core.md")
    lines = open(doc, encoding="utf-8").read().split("\n")
    for run in RUNS:
        d = json.load(open(os.path.join(results, run)))
        # The paragraph that introduces the run's tables ends with "(`run`):" or
        # "`run`):" (the list at the top names the files too, without the colon).
        pat = re.compile(r"`%s`\)?:\s*$" % re.escape(run))
        at = next((k for k, l in enumerate(lines) if pat.search(l)), None)
        if at is None:
            sys.exit("docs: no paragraph names %s" % run)
        replace_tables(lines, at + 1, [main_table(d), dec_table(d)])
    open(doc, "w", encoding="utf-8").write("\n".join(lines))


if __name__ == "__main__":
    main()
