"""rc_basis.py NAME...: the bases and means of the baseline and of c = 3 (bf3), each at its
own D of STED 0.01 (var_NAME.json), costed (i) by the model's class model and (ii) by an
emulation of the real coder (libstm/src/traj/payload_traj.c enc_sequence and
coding/range_coder.c stm__rc_enc_int: a fresh adaptive integer model per axis series,
12-bit probabilities, shift 5, zero flag with 3 contexts from the previous residual, sign,
unary class, two modelled mantissa bits, the rest direct; the order per column chosen on
its x series by sum log2(1 + 2|r|), as choose_order).  Tests whether the basis step
factor's saving survives the real coder's model."""
import os, sys, json
import numpy as np
from bmodel import Setup, round_half_away, temporal_series_bits
out_dir = os.environ.get('BC_OUT', '/tmp/bc')
ONE, MOVE, INIT = 4096, 5, 2048


def pred_res(s, o):
    r = s.astype(np.int64).copy()
    if o >= 1:
        r[1:] = s[1:] - s[:-1]
    if o == 2:
        r[2:] = s[2:] - 2 * s[1:-1] + s[:-2]
    return r


def seq_cost(r):
    zero = [INIT] * 3; sign = INIT
    cls = [[INIT] * 30 for _ in range(3)]; mant = [[INIT] * 3 for _ in range(31)]
    bits = 0.0; ctx = 1
    lg = np.log2
    def bit(p, b):
        nonlocal bits
        q = ONE - p if b else p
        bits += 12 - lg(q)
        return p - (p >> MOVE) if b else p + ((ONE - p) >> MOVE)
    for v in r.tolist():
        if v == 0:
            zero[ctx] = bit(zero[ctx], 0); ctx = 0; continue
        zero[ctx] = bit(zero[ctx], 1)
        sign = bit(sign, v < 0)
        mag = abs(v); c = mag.bit_length() - 1
        for i in range(30):
            cls[ctx][i] = bit(cls[ctx][i], c > i)
            if c == i: break
        node = 1
        for i in range(c - 1, max(c - 3, -1), -1):
            b = (mag >> i) & 1
            mant[c][node - 1] = bit(mant[c][node - 1], b); node = 2 * node + b
        if c > 2: bits += c - 2
        ctx = 1 if -2 <= v <= 2 else 2
    return bits


def choose(sx):
    return int(np.argmin([np.log2(1 + 2 * np.abs(pred_res(sx, o))).sum() for o in range(3)]))


def rc_cols(Q, F):
    """Q [3F, k] integers (axis-major), one order per column from its x series"""
    tot = 0.0
    for j in range(Q.shape[1]):
        s = Q[:, j].reshape(3, F)
        o = choose(s[0])
        tot += sum(seq_cost(pred_res(s[a], o)) for a in range(3))
    return tot


def rc_mean(qm, F):
    s = qm.reshape(3, F)
    return sum(seq_cost(pred_res(s[a], choose(s[a]))) for a in range(3))


res = {}
for name in sys.argv[1:]:
    v = json.load(open(f'{out_dir}/var_{name}.json'))
    S = Setup(name, labels=np.load(f'{out_dir}/labels_{name}.npy'))
    F = S.F; nvf = S.V * F
    row = {}
    for tag, bf in (('base', 1.0), ('bf3', 3.0)):
        D = v[tag]['sted']['D']
        cm = rc = 0.0
        for sb in S.subs:
            f = sb.fit; k = f.k_for_step(D, 64.0)
            Db = D * bf
            qm = round_half_away(f.m / (D / np.sqrt(f.V))).astype(np.int64)   # bfC: the basis only
            Qw = round_half_away(f.W[:, :k] * f.S[:k] / Db).astype(np.int64)
            cm += temporal_series_bits(qm[:, None], F) + temporal_series_bits(Qw, F)
            rc += rc_mean(qm, F) + rc_cols(Qw, F)
        row[tag] = dict(D=D, class_model=cm / nvf, rc_emul=rc / nvf, total_model=v[tag]['sted']['bpvf'])
    row['saving_class'] = row['base']['class_model'] - row['bf3']['class_model']
    row['saving_rc'] = row['base']['rc_emul'] - row['bf3']['rc_emul']
    # the total ratio with the basis+mean part re-costed by the emulated coder
    tb = row['base']['total_model'] - row['base']['class_model'] + row['base']['rc_emul']
    t3 = row['bf3']['total_model'] - row['bf3']['class_model'] + row['bf3']['rc_emul']
    row['ratio_class'] = row['bf3']['total_model'] / row['base']['total_model']
    row['ratio_rc'] = t3 / tb
    res[name] = row
    print(name, json.dumps(row), flush=True)
json.dump(res, open(f'{out_dir}/rc_basis_{"_".join(sys.argv[1:])}.json', 'w'), indent=1)
