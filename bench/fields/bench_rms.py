#!/usr/bin/env python3
"""A target RMS error against an error bound, on the beam (issue 15): bits per value
of every array when libstm is given a target relative RMS error, and when it is given
instead the loosest error bound that meets the same RMS.

    python bench_rms.py SHARED_DATA_DIR [OUT.json]

Reads ``fields/beam/beam.pvd`` with meshio (bench_fields.read_pvd) and, for every
array [F, N, C] alone and every target ``rel`` in TARGETS, with T = rel times the
array's range (largest minus smallest value over every component and step):

- RMS mode: ``bounds={name: ("rms_rel", rel)}`` (pystm passes the range as the
  reference range); every segment's RMS error, measured here on the decoded values,
  must be at most T;
- bound mode: ``bounds={name: ("abs", b)}`` for the largest b whose decoded RMS error,
  measured here, is at most T: doubled from T (which always meets it: every error is
  within b) until it misses, then bisected (BISECT steps, a ratio of 2**(1/2**BISECT));
  every value must be within b.  This is the best a bound can do for the target, found
  with the answer at hand (10 to 20 encodes);
- and, for scale, the bound b = T, what one would pass for the target without a
  search (it always meets it, with an RMS of about T / sqrt(3)).

The positions are coded at libstm's default in both modes, so the arrays' segments
are the same.  One run per setting; the bytes are the array's own (Encoded.arrays).
"""
from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_fields import read_pvd  # noqa: E402

TARGETS = (1e-3, 1e-4)
BISECT = 8


def measure(pystm, times, points, cells, name, a, spec):
    """(bits per value, whole-file RMS, largest segment RMS, largest error, stats,
    seconds to encode)."""
    t0 = time.perf_counter()
    data = pystm.encode(points, cells, times, point_data={name: a}, bounds={name: spec})
    secs = time.perf_counter() - t0
    (st,) = [s for s in data.arrays if s.name == name]
    r = pystm.open(bytes(data))
    back = np.asarray(r.point_data[name][:]).reshape(a.shape)
    err = back - a
    seg = max(float(np.sqrt(np.mean(err[s.first_frame:s.first_frame + s.num_frames] ** 2)))
              for s in r.segments)
    return (8 * st.bytes / a.size, float(np.sqrt(np.mean(err ** 2))), seg,
            float(np.abs(err).max()), st, secs)


def main():
    if len(sys.argv) not in (2, 3):
        raise SystemExit(__doc__)
    import pystm

    times, points, hexes, arrays = read_pvd(os.path.join(sys.argv[1], "fields/beam/beam.pvd"))
    cells = (np.full(len(hexes), 12, np.uint8),
             np.arange(0, 8 * len(hexes) + 1, 8, dtype=np.uint32), hexes.ravel())
    rows = []
    for name, a in arrays.items():
        rng = float(a.max() - a.min())
        for rel in TARGETS:
            target = rel * rng
            bits, rms, seg, mx, st, secs = measure(pystm, times, points, cells, name, a,
                                                   ("rms_rel", rel))
            if not seg <= target or st.missed:
                raise SystemExit(f"{name} at RMS {rel:g}: segment RMS {seg:g} above {target:g}")
            row = {"array": name, "rel": rel, "target": target,
                   "rms_mode": {"bits": bits, "rms": rms, "max_error": mx, "bound": st.bound,
                                "encode_s": secs}}

            def bounded(b):
                out = measure(pystm, times, points, cells, name, a, ("abs", b))
                if not out[3] <= b:
                    raise SystemExit(f"{name} at bound {b:g}: error {out[3]:g}")
                return out
            lo, hi = target, None
            best = bounded(lo)
            assert best[1] <= target, (name, rel, best[1], target)
            row["bound_t"] = {"bits": best[0], "rms": best[1], "encode_s": best[5]}
            b = 2 * lo
            for _ in range(12):
                out = bounded(b)
                if out[1] <= target:
                    lo, best = b, out
                    b *= 2
                else:
                    hi = b
                    break
            for _ in range(BISECT if hi else 0):
                mid = float(np.sqrt(lo * hi))
                out = bounded(mid)
                if out[1] <= target:
                    lo, best = mid, out
                else:
                    hi = mid
            row["bound_mode"] = {"bound": lo, "bound_rel": lo / rng, "bits": best[0],
                                 "rms": best[1], "max_error": best[3]}
            rows.append(row)
            print(json.dumps(row), flush=True)
    print()
    print("| array | target RMS / range | RMS mode: bits/value (RMS / target) | "
          "best bound: bound / range | bits/value (RMS / target) | bound = target: "
          "bits/value (RMS / target) |")
    print("|---|---|---|---|---|---|")
    for row in rows:
        r, b, t = row["rms_mode"], row["bound_mode"], row["bound_t"]
        tt = row["target"]
        print(f"| {row['array']} | {row['rel']:g} | {r['bits']:.3f} ({r['rms'] / tt:.2f})"
              f" | {b['bound_rel']:.3g} | {b['bits']:.3f} ({b['rms'] / tt:.2f})"
              f" | {t['bits']:.3f} ({t['rms'] / tt:.2f}) |")
    print("encode seconds, RMS mode / one bound: %.2f / %.2f" % (
        sum(r["rms_mode"]["encode_s"] for r in rows),
        sum(r["bound_t"]["encode_s"] for r in rows)))
    if len(sys.argv) == 3:
        with open(sys.argv[2], "w") as f:
            json.dump({"data": "beam", "pystm": pystm.__version__, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
