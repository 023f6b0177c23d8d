"""Candidate 6 (from what where_bits.py showed): backward-adaptive choice of the
predictor per vertex and component, no side information.  Candidate predictions of
every value (position order): the parallelograms' mean, the solid, each parallelogram
alone, each earlier neighbour's value, the previous frame, and the previous frame plus
the change of each of those (Lorenzo forms): up to 21.  For frame f the coder takes, per
vertex and component, the candidate whose accumulated |error| on the frames before f in
the chunk (decay lam) is least (the decoder can compute the same from decoded frames);
the chunk's first frame uses the parallelograms' mean.  Residuals costed with the
48-context model of candidates.py (ctx) and the current model (base).  Also the
oracle: the best candidate per value chosen knowing the value (a lower bound for this
candidate set, its side information not counted; not achievable).
Usage: python adaptive.py [ARRAYS...]  writes adaptive_<arrays>.json"""
import os, sys, json
import numpy as np
from proto import grid, Mesh, predict, spatial, _mean_pg, _mean_nb, _solid, llround, CHUNK
from candidates import ctx_bits, base_bits, mesh
HERE = os.path.dirname(os.path.abspath(__file__))
z = np.load(os.path.join(HERE, "beam.npz"))


def spatial_candidates(X):
    """[K, F, V, C] spatial predictions of X (position order)."""
    F, V, C = X.shape
    base, has = spatial(mesh, X, False)
    base = np.where(has[None, :, None], base, 0)
    out = [base]
    sol = np.where(mesh.sol_ok[None, :, None], _solid(mesh, X), base)
    out.append(sol)
    for k in range(4):
        ok = (mesh.pg_n > k)[None, :, None]
        v = X[:, mesh.pg_a[:, k]] + X[:, mesh.pg_c[:, k]] - X[:, mesh.pg_b[:, k]]
        out.append(np.where(ok, v, base))
    for k in range(4):
        ok = (mesh.nb_n > k)[None, :, None]
        out.append(np.where(ok, X[:, mesh.nb_i[:, k]], base))
    return np.stack(out)


def candidates_of(X):
    F = X.shape[0]
    prev = np.concatenate([np.zeros_like(X[:1]), X[:-1]])
    S = spatial_candidates(X)
    D = spatial_candidates(X - prev)                     # spatial predictions of the change
    T = prev[None] + D
    cand = np.concatenate([S, prev[None], T])
    valid = np.ones((cand.shape[0], F), bool)
    first = (np.arange(F) % CHUNK == 0)
    valid[S.shape[0]:, first] = False
    return cand, valid


def adaptive(X, lam, per_vertex):
    F, V, C = X.shape
    cand, valid = candidates_of(X)
    K = cand.shape[0]
    E = np.abs(cand - X[None]).astype(float)             # K,F,V,C
    if per_vertex:
        E = np.repeat(E.sum(3, keepdims=True), C, 3)
    P = np.empty_like(X)
    score = np.zeros((K, V, C))
    for f in range(F):
        if f % CHUNK == 0:
            score[:] = 0
            P[f] = cand[0, f]
            sc_valid = valid[:, f]
        else:
            s = np.where(valid[:, f - 1][:, None, None] & valid[:, f][:, None, None], score, np.inf)
            if f % CHUNK == 1:
                s = np.where(valid[:, f][:, None, None], score, np.inf)
            sel = np.argmin(s, 0)
            P[f] = np.take_along_axis(cand[:, f], sel[None], 0)[0]
        score = lam * score + np.where(valid[:, f][:, None, None], E[:, f], 0)
    return X - P


def oracle(X):
    cand, valid = candidates_of(X)
    E = np.abs(cand - X[None])
    E = np.where(valid[:, :, None, None], E, np.iinfo(np.int64).max)
    sel = np.argmin(E, 0)
    return X - np.take_along_axis(cand, sel[None], 0)[0]


if __name__ == "__main__":
    names = sys.argv[1:] or ["S", "E", "RF", "ERROR"]
    out = {}
    for name in names:
        a = z["a_" + name]
        for rel in (1e-3, 1e-5):
            G, step, bound, e = grid(a, rel)
            X = G[:, mesh.order]
            row = {"grid_max_err_over_bound": e}
            for lam in (0.0, 0.5, 0.9):
                for pv in (False, True):
                    R = adaptive(X, lam, pv)
                    row[f"adapt lam={lam} {'vertex' if pv else 'comp'}"] = ctx_bits(R)
            row["oracle (not achievable)"] = ctx_bits(oracle(X))
            out[f"{name}@{rel:g}"] = row
            print(name, rel, {k: round(v, 3) for k, v in row.items()}, flush=True)
    json.dump(out, open(os.path.join(HERE, "adaptive_%s.json" % "_".join(names)), "w"), indent=1)
