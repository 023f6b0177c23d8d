"""colstats.py NAME...: per basis column (baseline, D of STED 0.01, real labels): bits per
value under the class model, by column index band, and the share of the column's
energy above a quarter of the temporal band (DCT), averaged over the groups"""
import os, sys, json
import numpy as np
import scipy.fft as sfft
from bmodel import Setup, round_half_away, temporal_series_bits
out_dir = os.environ.get('BC_OUT', '/tmp/bc')
for name in sys.argv[1:]:
    D = json.load(open(f'{out_dir}/var_{name}.json'))['base']['sted']['D']
    S = Setup(name, labels=np.load(f'{out_dir}/labels_{name}.npy'))
    F = S.F
    rows = {}
    for sb in S.subs:
        f = sb.fit; k = f.k_for_step(D, 64.0)
        Qw = round_half_away(f.W[:, :k] * f.S[:k] / D)
        for j in range(k):
            b = temporal_series_bits(Qw[:, j:j + 1], F) / (3 * F)
            d = sfft.dct(f.W[:, j].reshape(3, F), type=2, norm='ortho', axis=1)
            hi = float((d[:, F // 4:] ** 2).sum() / (d ** 2).sum())
            band = 0 if j < 4 else 1 if j < 8 else 2 if j < 16 else 3 if j < 32 else 4
            rows.setdefault(band, []).append((b, hi, np.abs(Qw[:, j]).mean()))
    print(name, f'F={F}')
    for band, lab in enumerate(('0-3', '4-7', '8-15', '16-31', '32+')):
        if band in rows:
            a = np.array(rows[band])
            print(f'  columns {lab:6s}: n {len(a):4d}  bits/value {a[:, 0].mean():.2f}  '
                  f'energy above F/4 {a[:, 1].mean():.3f}  mean |q| {a[:, 2].mean():.1f}')
