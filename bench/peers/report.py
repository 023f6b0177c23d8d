#!/usr/bin/env python3
"""Renders docs/benchmarks.md and its plots from bench/results/peers.json (and
bench/results/scale.json when present).

Rate at a target KG: on each codec's Pareto front (points sorted by bpvf, keeping
those that lower KG), log(bpvf) is interpolated linearly in log(KG) between the two
front points around the target.  "not reached" when no point reaches it;
"<= x" when even the coarsest point is below the target (the rate needed is at most
that).  Usage: report.py PEERS.json OUT.md [SCALE.json]
"""

from __future__ import annotations

import json
import math
import os
import sys

from methods import DEFAULT_NAME


def front(points, key="kg"):
    pts = sorted((p for p in points if p[key] > 0 or key == "kg"), key=lambda p: p["bpvf"])
    out, best = [], math.inf
    for p in pts:
        if p[key] < best:
            out.append(p)
            best = p[key]
    return out


def rate_at(points, target, key="kg"):
    """(bpvf, flag, nearest point) needed to reach `key` <= target; flag is '' for an
    interpolated value, '<=' for an upper bound, None when not reached."""
    f = front(points, key)
    if not f:
        return None, None, None
    if f[0][key] <= target:
        return f[0]["bpvf"], "<=", f[0]
    for a, b in zip(f, f[1:]):
        if a[key] > target >= b[key]:
            if a[key] <= 0 or b[key] <= 0:
                return b["bpvf"], "<=", b
            t = (math.log(target) - math.log(a[key])) / (math.log(b[key]) - math.log(a[key]))
            return math.exp(math.log(a["bpvf"]) + t * (math.log(b["bpvf"]) - math.log(a["bpvf"]))), "", b
    return None, None, None


def fmt_rate(r):
    value, flag, _ = r
    if value is None:
        return "not reached"
    return f"{flag}{value:.3g}" if flag else f"{value:.3g}"


def plot(ds, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(21, 6.2))
    for ax, key, label in zip(axes, ["kg", "sted", "normal_mean_deg", "max_error_rel"],
                              ["KG error (%)", "STED (fraction)", "mean normal error (degrees)",
                               "max error / bbox diagonal"]):
        for c in ds["codecs"]:
            pts = [p for p in c["points"] if p.get(key, 0) > 0]
            if not pts:
                continue
            pts.sort(key=lambda p: p["bpvf"])
            if c["name"] == DEFAULT_NAME:
                # The operating point of the default: a star on every plot.
                ax.plot([p["bpvf"] for p in pts], [p[key] for p in pts], "*", color="red",
                        markersize=15, label=c["name"], zorder=5)
                continue
            style = "-o" if c["family"] == "libstm" else "--."
            ax.plot([p["bpvf"] for p in pts], [p[key] for p in pts], style, label=c["name"],
                    markersize=4, linewidth=1.2 if c["family"] == "libstm" else 0.9)
        if key == "sted":
            ax.axhline(0.01, color="grey", linewidth=0.8, linestyle=":")
        if key == "normal_mean_deg":
            ax.axhline(1.0, color="grey", linewidth=0.8, linestyle=":")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("bpvf (positions, connectivity left out)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    # Below the plots, so that it hides no point (the default's star among them).
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=5, frameon=False)
    fig.suptitle(f"{ds['name']} ({ds['vertices']} vertices, {ds['frames']} frames)")
    fig.tight_layout(rect=(0, 0.17, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def visual(p):
    """The default's visual criteria met by a measured point."""
    return (p.get("sted", math.inf) <= 0.01 * (1 + 1e-6) and
            p.get("normal_mean_deg", math.inf) <= 1.0 and
            p.get("normal_p95_deg", math.inf) <= 3.0)


def best_peer(ds, target, key):
    """(rate tuple, name) of the non-trajectory codec with the lowest rate at key <= target."""
    best = ((None, None, None), None)
    for c in ds["codecs"]:
        if c["family"] == "libstm":
            continue
        r = rate_at(c["points"], target, key)
        if r[0] is not None and (best[0][0] is None or r[0] < best[0][0]):
            best = (r, c["name"])
    return best


def codec_of(ds, name):
    for c in ds["codecs"]:
        if c["name"] == name:
            return c
    return None


def whole_at(points, target, key="kg"):
    """bpvf of the whole file (connectivity included) at the front point used by
    rate_at, scaled by that point's whole/position ratio."""
    r = rate_at(points, target, key)
    if r[0] is None or r[2] is None:
        return None
    p = r[2]
    return r[0] * p["bpvf_whole"] / p["bpvf"] if p["bpvf"] > 0 else None


def codec_sections(run, w):
    """The trajectory codec (codec 3) against the targets of issue #8."""
    w("## The trajectory codec (codec 3) against its targets")
    w("")
    w("Positions only, as everywhere on this page; \"whole\" adds the connectivity (CONN "
      "encoding 2, docs/connectivity.md), i.e. the entire `.stm` file. Targets: at KG "
      "0.5 % at most 0.5 bpvf (0.7 on cow), at KG 0.1 % at most 2 bpvf.")
    w("")
    w("| data | KG 1 % | KG 0.5 % | whole at 0.5 % | KG 0.1 % | whole at 0.1 % | best peer at 0.5 % "
      "| ratio | encode s at 0.5 % | decode MB/s |")
    w("|---|---|---|---|---|---|---|---|---|---|")
    for ds in run["datasets"]:
        c = codec_of(ds, "trajectory codec, target KG")
        if not c:
            continue
        rates = [rate_at(c["points"], t) for t in (1.0, 0.5, 0.1)]
        wh = [whole_at(c["points"], t) for t in (0.5, 0.1)]
        (pr, _, _), pn = best_peer(ds, 0.5, "kg")
        near = rates[1][2]
        ratio = f"{rates[1][0] / pr:.3f} (1/{pr / rates[1][0]:.0f})" if rates[1][0] and pr else "-"
        w(f"| {ds['name']} | {fmt_rate(rates[0])} | {fmt_rate(rates[1])} | "
          f"{wh[0]:.3g} | {fmt_rate(rates[2])} | {wh[1]:.3g} | "
          f"{pn or '-'}: {pr:.3g} | {ratio} | "
          f"{near['encode_s']:.2f} | {near['decode_mb_s']:.0f} |" if near and wh[0] and wh[1] and pr
          else f"| {ds['name']} | " + " | ".join(fmt_rate(r) for r in rates) + " | - | - | - | - | - | - |")
    w("")
    w("### At STED 0.01")
    w("")
    w("Rate at STED 0.01 (a fraction): the trajectory codec with `target_sted`, and with "
      "`target_kg` (whichever is lower is libstm's), against the best peer at the same STED. "
      "Target: at most 1/5 of the best peer's bits.")
    w("")
    w("| data | libstm, target STED | libstm, target KG | best peer | bpvf | ratio |")
    w("|---|---|---|---|---|---|")
    for ds in run["datasets"]:
        cs = codec_of(ds, "trajectory codec, target STED")
        ck = codec_of(ds, "trajectory codec, target KG")
        if not cs or not ck:
            continue
        rs = rate_at(cs["points"], 0.01, "sted")
        rk = rate_at(ck["points"], 0.01, "sted")
        (pr, pf, _), pn = best_peer(ds, 0.01, "sted")
        mine = min(x for x in (rs[0], rk[0], math.inf) if x is not None)
        ratio = f"{mine / pr:.3f} (1/{pr / mine:.1f})" if pr and mine < math.inf else "-"
        w(f"| {ds['name']} | {fmt_rate(rs)} | {fmt_rate(rk)} | {pn or 'not reached'} | "
          f"{(pf or '') + format(pr, '.3g') if pr else '-'} | {ratio} |")
    w("")
    w("### At a mean normal error of 1 degree")
    w("")
    w("Rate at a mean vertex-normal error of 1 degree (docs/metrics.md; issue 17's target "
      "for the default, with its 95th percentile at most 3 degrees): the trajectory codec with "
      "`target_sted` and with `target_kg` (whichever is lower), against the best peer.")
    w("")
    w("| data | libstm, target STED | libstm, target KG | p95 there (degrees) | best peer | bpvf | ratio |")
    w("|---|---|---|---|---|---|---|")
    for ds in run["datasets"]:
        cs = codec_of(ds, "trajectory codec, target STED")
        ck = codec_of(ds, "trajectory codec, target KG")
        if not cs or not ck or not all("normal_mean_deg" in p for p in cs["points"] + ck["points"]):
            continue
        rs = rate_at(cs["points"], 1.0, "normal_mean_deg")
        rk = rate_at(ck["points"], 1.0, "normal_mean_deg")
        (pr, pf, _), pn = best_peer(ds, 1.0, "normal_mean_deg")
        both = [r for r in (rs, rk) if r[0] is not None]
        best = min(both, key=lambda r: r[0]) if both else None
        ratio = f"{best[0] / pr:.3f} (1/{pr / best[0]:.1f})" if pr and best else "-"
        p95 = f"{best[2]['normal_p95_deg']:.2f}" if best and best[2] else "-"
        w(f"| {ds['name']} | {fmt_rate(rs)} | {fmt_rate(rk)} | {p95} | {pn or 'not reached'} | "
          f"{(pf or '') + format(pr, '.3g') if pr else '-'} | {ratio} |")
    w("")
    w("### The default")
    w("")
    w("The default's operating point (no rate control given: libstm's visual default, "
      "docs/codec.md; the red star on every plot) against its promise (STED <= 0.01, mean "
      "normal error <= 1 degree, its 95th percentile <= 3 degrees, KG <= 0.5 %; measured "
      "here on the decode) and against the best peer point that meets the same three "
      "visual criteria.")
    w("")
    w("| data | bpvf | whole | KG % | STED | normals mean / p95 ° | promise | best peer meeting it "
      "| bpvf | ratio | encode s |")
    w("|---|---|---|---|---|---|---|---|---|---|---|")
    for ds in run["datasets"]:
        c = codec_of(ds, DEFAULT_NAME)
        if not c or not c["points"] or "normal_mean_deg" not in c["points"][0]:
            continue
        p = c["points"][0]
        kept = visual(p) and p["kg"] <= 0.5 * (1 + 1e-6)
        peer, pn = None, None
        for o in ds["codecs"]:
            if o["family"] == "libstm":
                continue
            for q in o["points"]:
                if visual(q) and (peer is None or q["bpvf"] < peer["bpvf"]):
                    peer, pn = q, o["name"]
        ratio = f"{p['bpvf'] / peer['bpvf']:.3f} (1/{peer['bpvf'] / p['bpvf']:.1f})" if peer else "-"
        w(f"| {ds['name']} | {p['bpvf']:.3g} | {p['bpvf_whole']:.3g} | {p['kg']:.3f} | "
          f"{p['sted']:.4f} | {p['normal_mean_deg']:.2f} / {p['normal_p95_deg']:.2f} | "
          f"{'kept' if kept else 'MISSED'} | {pn or 'none'} | "
          f"{format(peer['bpvf'], '.3g') if peer else '-'} | {ratio} | {p['encode_s']:.2f} |")
    w("")
    w("### Error-bounded: against SZ3 at the same bound")
    w("")
    w("Rate at a maximum coordinate error of 1e-3 and 1e-4 of the bounding-box diagonal "
      "(every coordinate, measured on the decoded output). Target: at most 1/5 of SZ3's "
      "bits.")
    w("")
    w("| data | libstm 1e-3 | SZ3 1e-3 | ratio | libstm 1e-4 | SZ3 1e-4 | ratio |")
    w("|---|---|---|---|---|---|---|")
    for ds in run["datasets"]:
        cb = codec_of(ds, "trajectory codec, error-bounded")
        sz = codec_of(ds, "SZ3 (absolute bound)")
        if not cb or not sz:
            continue
        cells = []
        for t in (1e-3, 1e-4):
            a = rate_at(cb["points"], t * (1 + 1e-9), "max_error_rel")
            b = rate_at(sz["points"], t * (1 + 1e-9), "max_error_rel")
            ratio = f"{a[0] / b[0]:.3f} (1/{b[0] / a[0]:.1f})" if a[0] and b[0] else "-"
            cells += [fmt_rate(a), fmt_rate(b), ratio]
        w(f"| {ds['name']} | " + " | ".join(cells) + " |")
    w("")


def render_fields(w, path):
    """The fields section (issue 15) from bench/results/fields.json (bench/fields)."""
    with open(path) as f:
        r = json.load(f)
    w(f"## Field data: {r['data']} ({r['points']} points, {r['cells']} hexahedra, "
      f"{r['frames']} steps)")
    w("")
    w("Every point array of real solver output (CalculiX, `../shared/data/fields/beam`: "
      "float64 values printed with 6 significant digits), stored on its own, in bits per "
      "value; the bounds are absolute, 1e-3 and 1e-5 of each array's range, and every "
      "stored array was decoded and checked (exact ones bit for bit, bounded ones on every "
      "value). SZ3 and zfp get the better of two layouts ([F, N, C] and [C, F, N]). "
      "`bench/fields/run.sh` makes this section.")
    w("")
    w("| array | exact: libstm | fpzip | zlib -9 | 1e-3: libstm | SZ3 | zfp | libstm/SZ3 | "
      "1e-5: libstm | SZ3 | zfp | libstm/SZ3 |")
    w("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in r["rows"]:
        e = row["exact"]
        cells = [f"{row['array']} ({row['components']})", f"{e['libstm']:.2f}",
                 f"{e['fpzip']:.2f}", f"{e['zlib']:.2f}"]
        for b in row["bounded"]:
            cells += [f"{b['libstm']:.3f}", f"{b['sz3']:.3f}", f"{b['zfp']:.3f}",
                      f"1/{b['sz3'] / b['libstm']:.1f}"]
        w("| " + " | ".join(cells) + " |")
    w("")
    if "whole" in r:
        w(f"The whole series (positions, cells, times and every array) against its "
          f"zlib-compressed `.pvd` of `.vtu` files ({r['pvd_bytes'] / 1e6:.1f} MB):")
        w("")
        w("| arrays | positions | `.stm` bytes | ratio to the `.pvd` | positions: KG % | "
          "largest error |")
        w("|---|---|---|---|---|---|")
        for x in r["whole"]:
            arrays = "exact" if not x["arrays_rel"] else f"{x['arrays_rel']:g} of each range"
            pos = x["positions"] if isinstance(x["positions"], str) else \
                f"within {x['positions']:g} of the diagonal"
            w(f"| {arrays} | {pos} | {x['bytes']:,} | {x['ratio']:.1f} | "
              f"{x['positions_kg']:.4f} | {x['positions_max_error']:.3g} |")
        w("")

def main():
    peers_path, out_md = sys.argv[1], sys.argv[2]
    scale_path = sys.argv[3] if len(sys.argv) > 3 else None
    with open(peers_path) as f:
        run = json.load(f)
    docs = os.path.dirname(os.path.abspath(out_md))
    img_dir = os.path.join(docs, "img")
    os.makedirs(img_dir, exist_ok=True)
    L = []
    w = L.append
    m = run["machine"]
    w("# libstm against its peers: rate, distortion and speed")
    w("")
    w("Generated by `bench/peers/report.py` from `bench/results/peers.json`; do not edit by "
      "hand. Re-run with `bench/peers/run.sh` (it installs the peers into a virtual "
      "environment first; see *How measured*).")
    w("")
    w(f"Measured {run['date']}, libstm {run['libstm_version']}, {m['cpus']} CPUs ({m['cpu']}), "
      f"Python {m['python']}, numpy {m['numpy']}, OPENBLAS_NUM_THREADS="
      f"{m['OPENBLAS_NUM_THREADS']}; timings are medians of {run['repeat']} runs"
      + (f"; every sequence cut to {run['frames_cut']} frames" if run["frames_cut"] else "")
      + f". Whole run: {run['seconds']:.0f} s.")
    w("")
    if run.get("note"):
        w(f"Conditions of this run: {run['note']}")
        w("")
    w("**bpvf counts positions only**: every codec's bytes except the connectivity "
      "(libstm's CONN chunk is subtracted; the peers store none). libstm's whole-file rate, "
      "connectivity included, is in `peers.json` (`bpvf_whole`).")
    w("")

    codec_sections(run, w)

    # Ratio table at KG 0.5 % for every data set.
    w("## libstm's rate against the best peer at KG 0.5 %")
    w("")
    w("Ratio = the best libstm mode's bpvf / the best peer's bpvf at the same KG (< 1: "
      "libstm needs fewer bits). Peers: SZ3, zfp, fpzip, Draco, the numpy PCA baselines and "
      "float32 + zlib.")
    w("")
    w("| data | best libstm mode | bpvf | best peer | bpvf | ratio |")
    w("|---|---|---|---|---|---|")
    for ds in run["datasets"]:
        best = {"libstm": (None, None), "peer": (None, None)}
        for c in ds["codecs"]:
            r = rate_at(c["points"], 0.5)
            if r[0] is None:
                continue
            side = "libstm" if c["family"] == "libstm" else "peer"
            if best[side][0] is None or r[0] < best[side][0][0]:
                best[side] = (r, c["name"])
        (lr, ln), (pr, pn) = best["libstm"], best["peer"]
        ratio = f"{lr[0] / pr[0]:.2f}" if lr and pr else "-"
        w(f"| {ds['name']} | {ln or 'not reached'} | {fmt_rate(lr) if lr else '-'} | "
          f"{pn or 'not reached'} | {fmt_rate(pr) if pr else '-'} | {ratio} |")
    w("")

    for ds in run["datasets"]:
        w(f"## {ds['name']} ({ds['vertices']} vertices, {ds['frames']} frames)")
        w("")
        w("Rate (bpvf) each method needs to reach a KG error, and its speed at KG 0.5 % "
          "(the nearest measured point at or below the target).")
        w("")
        w("| method | KG 1 % | KG 0.5 % | KG 0.1 % | STED at KG 0.5 % | normals mean / p95 ° at KG 0.5 % "
          "| max err / diag at KG 0.5 % | encode MB/s | decode MB/s |")
        w("|---|---|---|---|---|---|---|---|---|")
        for c in ds["codecs"]:
            rates = [rate_at(c["points"], t) for t in run["kg_targets"]]
            near = rates[1][2]
            speed = (f"{near['encode_mb_s']:.1f} | {near['decode_mb_s']:.1f}" if near else "- | -")
            normals = (f"{near['normal_mean_deg']:.2f} / {near['normal_p95_deg']:.2f}"
                       if near and "normal_mean_deg" in near else "-")
            extra = (f"{near['sted']:.4f} | {normals} | {near['max_error_rel']:.2e}" if near
                     else "- | - | -")
            w(f"| {c['name']} | " + " | ".join(fmt_rate(r) for r in rates) +
              f" | {extra} | {speed} |")
            if c.get("failures"):
                w(f"| &nbsp;&nbsp;(failed settings: "
                  + "; ".join(f"{x['params']}: {x['error'][:60]}" for x in c["failures"])
                  + ") ||||||||")
        img = f"img/peers-{ds['name']}.png"
        plot(ds, os.path.join(docs, img))
        w("")
        w(f"![rate-distortion curves of {ds['name']}]({img})")
        w("")

    if scale_path and os.path.exists(scale_path):
        with open(scale_path) as f:
            s = json.load(f)
        w("## Scale: streaming a large animation")
        w("")
        w(f"A generated animation of {s['vertices']:,} vertices and {s['frames']} frames "
          f"({s['input_bytes'] / 1e9:.2f} GB of float32), pushed one frame at a time into "
          f"`pystm.Encoder` ({', '.join(f'{k} {v}' for k, v in s['params'].items())}), "
          f"written to a file. "
          f"The frames are generated one by one, so the input never exists in memory whole.")
        w("")
        w("| encode time | throughput | output | bpvf | peak RSS of the process | peak / input |")
        w("|---|---|---|---|---|---|")
        w(f"| {s['encode_s']:.1f} s | {s['throughput_mb_s']:.1f} MB/s | "
          f"{s['output_bytes'] / 1e6:.1f} MB | {s['bpvf']:.3f} | {s['peak_rss_bytes'] / 1e9:.2f} GB | "
          f"{s['peak_rss_bytes'] / s['input_bytes']:.3f} |")
        w("")
        w(f"Generation is included in neither time (it is timed apart: {s['generate_s']:.1f} s). "
          f"Spot check of the result: KG {s['kg_sample']:.4f} % on frames "
          f"{s['sample_frames']} decoded back.")
        w("")

    fields_path = os.path.join(os.path.dirname(peers_path), "fields.json")
    if os.path.exists(fields_path):
        render_fields(w, fields_path)

    w("## How measured")
    w("")
    w("- One command: `bench/peers/run.sh` creates `build/bench-venv` with the peers from PyPI "
      "(`bench/peers/requirements.txt`: pysz for SZ3, zfpy, fpzip, DracoPy, numpy, "
      "matplotlib) and pystm (`pip install .`), runs `bench_peers.py` on every data set of "
      "`../shared/data`, `scale.py`, then this report.")
    w("- Every point is measured on the codec's **decoded** output, never on its claims. KG "
      "is libstm's C metric, cross-checked on every point against an independent numpy "
      "implementation (agreement to 1e-6 relative is required; the run stops otherwise). "
      "STED is libstm's C metric (Vasa & Skala's defaults, a fraction). The max error is the "
      "largest absolute coordinate error over the bounding-box diagonal of the animation.")
    w("- Times: wall clock of encode (array in, bytes out) and decode (bytes in, array out), "
      "median of the repeats, OPENBLAS_NUM_THREADS=1 (numpy's BLAS included). MB/s are of "
      "float32 positions (12 V F bytes).")
    w("- Codecs and sweeps (`bench/peers/methods.py`):")
    w("  - the trajectory codec (codec 3, long blocks) over target KG 4 % .. 0.025 %, target "
      "STED 0.1 .. 0.005 and error bounds 1e-2 .. 3e-5 of the diagonal (`max_error_rel`, "
      "relative to the whole animation's bounding box);")
    w("  - libstm (through pystm): the adaptive segmentation (the paper) and fixed blocks "
      "(its Adapted PCA), float32 payload over an omega sweep, and quantized payloads over "
      "(omega, bits) pairs;")
    w("  - SZ3 with absolute bounds and zfp in fixed-accuracy mode, both from 1e-2 to 1e-6 "
      "of the bounding-box diagonal, on the [F, V, 3] float32 array;")
    w("  - fpzip with 10-24 bits of precision;")
    w("  - Draco, one point cloud per frame with the vertex order preserved, 8-20 "
      "quantization bits (the positions only);")
    w("  - PCA in numpy (shape space, Alexa & Mueller): the whole sequence and blocks of 25 "
      "frames, the factors as float32 or 16-bit uniform codes, then zlib;")
    w("  - float32 + zlib (level 6), as VTK's XML writers store positions.")
    w("- A sweep stops once a point has KG below 0.03 %.")
    w("")
    with open(out_md, "w") as f:
        f.write("\n".join(L) + "\n")
    print(f"wrote {out_md}")


if __name__ == "__main__":
    main()
