"""Candidates 2 and 3: better contexts and cross-component prediction of the residuals,
on the residuals of the best array_codec.c mesh predictor (4..7) of each array, costed
with the same adaptive binary coder as proto.baseline_bits (only contexts or residuals
change).  Every candidate is lossless on the grid indices (residual coding), so its max
error is the grid's (checked in proto.grid and printed).
  base      : the current model (context: previous residual of the stream)
  ctx       : zero flag and class tree conditioned on the previous residual (3) x the
              earlier mesh neighbours' |r| in this frame (4 levels) x the same vertex's
              |r| in the previous frame and in the components already coded (4 levels):
              48 contexts
  xcomp     : each component's residual minus round(a . residuals of the components
              coded before it at the vertex), a fitted per block (least squares,
              C*(C-1)/2 floats in the header, not costed), then ctx
  xarray    : (E only) E's residuals minus round(B . S's residuals at the vertex),
              B [6x6] fitted, then xcomp and ctx (S is coded first at its own bound)
Usage: python candidates.py [ARRAYS...]   writes candidates_<arrays>.json"""
import os, sys, json
import numpy as np
from proto import grid, Mesh, predict, streams_order, code_length, prev_ctx, LOG, llround
HERE = os.path.dirname(os.path.abspath(__file__))
z = np.load(os.path.join(HERE, "beam.npz"))
mesh = Mesh(z["hexes"], z["points"].shape[1])


def best_mesh(G):
    from proto import baseline_bits
    best = None
    for p in range(4, 8):
        X, P = predict(G, mesh, p)
        R = X - P
        _, res, stream = streams_order(R)
        b = baseline_bits(res, stream)[0]
        if best is None or b < best[0]:
            best = (b, p, R)
    return best


def q4(x):
    return np.where(x == 0, 0, np.where(x <= 1, 1, np.where(x <= 3, 2, 3)))


def ctx_bits(R):
    """R [F,V,C] residuals in position order -> bits with the 48-context model."""
    F, V, C = R.shape
    A = np.abs(R).astype(float)
    w = (np.arange(4)[None, :] < mesh.nb_n[:, None])[None, :, :, None]
    nbm = (A[:, mesh.nb_i] * w).sum(2) / np.maximum(mesh.nb_n, 1)[None, :, None]
    prevA = np.concatenate([np.zeros_like(A[:1]), A[:-1]])
    prevA[np.arange(F) % 16 == 0] = 0
    cs = np.cumsum(A, axis=2) - A                       # components before c
    cm = cs / np.maximum(np.arange(C), 1)[None, None, :]
    other = (2 * prevA + cm * (np.arange(C) > 0)) / (2 + (np.arange(C) > 0))
    k = q4(nbm) * 4 + q4(other)
    key, res, stream = streams_order(R)
    kk = np.transpose(k, (0, 2, 1)).ravel()[key]
    pc = prev_ctx(res, stream)
    cx = (pc * 16 + kk).astype(np.int64)
    zero = np.zeros_like(cx)
    return code_length(res, stream, cx, cx, zero, 48, 48, 1, LOG)[0] / R.size


def base_bits(R):
    from proto import baseline_bits
    _, res, stream = streams_order(R)
    return baseline_bits(res, stream)[0] / R.size


def xcomp(R, src=None):
    """Residuals minus the rounded least-squares prediction from earlier components
    (or, with src, from the source residuals src [F,V,Cs] as well)."""
    F, V, C = R.shape
    out = R.copy()
    for c in range(C):
        cols = [R[..., j] for j in range(c)]
        if src is not None:
            cols += [src[..., j] for j in range(src.shape[2])]
        if not cols:
            continue
        Xm = np.stack([x.ravel() for x in cols], 1).astype(float)
        y = R[..., c].ravel().astype(float)
        coef = np.linalg.lstsq(Xm, y, rcond=None)[0]
        out[..., c] = R[..., c] - llround(Xm @ coef).reshape(F, V)
    return out


def main():
  names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
  out = {}
  for name in names:
      a = z["a_" + name]
      for rel in (1e-3, 1e-5):
          G, step, bound, e = grid(a, rel)
          b, p, R = best_mesh(G)
          row = {"predictor": p, "grid_max_err_over_bound": e, "base": base_bits(R), "ctx": ctx_bits(R)}
          if R.shape[2] > 1:
              row["xcomp"] = ctx_bits(xcomp(R))
          if name == "E":
              GS = grid(z["a_S"], rel)[0]
              RS = best_mesh(GS)[2]
              row["xarray"] = ctx_bits(xcomp(R, RS))
          out[f"{name}@{rel:g}"] = row
          print(name, rel, {k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
  json.dump(out, open(os.path.join(HERE, "candidates_%s.json" % "_".join(names)), "w"), indent=1)


if __name__ == "__main__":
    main()
