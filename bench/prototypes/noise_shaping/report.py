"""report.py: tables from res_*.json -> stdout (markdown)"""
import json, sys, glob
import numpy as np

import os
SETS = ['samba', 'chicken', 'cow', 'bone', 'robot-dance', 'vellum-cloth', 'horse-gallop']
PREFIX = os.environ.get('PREFIX', 'ext_')


def rate_at(rows, key, target):
    """bpvf where metric `key` crosses `target`, log-log interpolation between the two
    operating points that bracket it (None if no bracket)"""
    pts = sorted([(r['bpvf'], r[key]) for r in rows], key=lambda p: p[0])
    for (b0, m0), (b1, m1) in zip(pts, pts[1:]):
        if (m0 - target) * (m1 - target) <= 0 and m0 != m1 and m0 > 0 and m1 > 0:
            t = (np.log(target) - np.log(m0)) / (np.log(m1) - np.log(m0))
            return float(np.exp(np.log(b0) + t * (np.log(b1) - np.log(b0))))
    return None


def rate_bound(rows, key, target):
    """rate_at, or the lowest swept rate when every point already meets the target (the
    criterion does not bind in the swept range)"""
    r = rate_at(rows, key, target)
    if r is None and all(x[key] <= target for x in rows):
        return min(x['bpvf'] for x in rows)
    return r


def metric_at_rate(rows, key, rate):
    pts = sorted([(r['bpvf'], r[key]) for r in rows], key=lambda p: p[0])
    for (b0, m0), (b1, m1) in zip(pts, pts[1:]):
        if b0 <= rate <= b1:
            t = (np.log(rate) - np.log(b0)) / (np.log(b1) - np.log(b0))
            return float(np.exp(np.log(m0) + t * (np.log(m1) - np.log(m0))))
    return None


def main():
    files = {s: sorted(glob.glob(f'{PREFIX}{s}_merged.json')) + sorted(glob.glob(f'{PREFIX}{s}.json')) + sorted(glob.glob(f'{PREFIX}{s}_[0-9]*.json')) for s in SETS}
    sets = [s for s in SETS if files[s]]
    res = {s: json.load(open(files[s][0])) for s in sets}
    methods = []
    only = os.environ.get('ONLY')
    for s in sets:
        for m in res[s]:
            if m not in methods and not m.startswith('_') and m != 'trunc' and (not only or m in only.split(',')):
                methods.append(m)
    crit = [('sted', 0.01), ('nmean', 1.0), ('np95', 3.0)]
    if os.environ.get('KGCRIT'):
        crit = [('kg', 0.5), ('kg', 0.1)]
    print('## Rate needed, relative to ' + ('the best of keep factors 4/64/1024 (what the STED search does today)' if os.environ.get('REF') == 'min' else 'the baseline (keep factor 4)') + f' (model bpvf without connectivity; files {PREFIX}*)\n')
    print('Rate at which the method reaches the criterion divided by the baseline\'s rate at the same criterion; '
          '(abs bpvf); "-" = not reached in the swept range.\n')
    hdr = '| method | ' + ' | '.join(f'{s} {c}={t}' for s in sets for c, t in crit) + ' |'
    print(hdr); print('|' + '---|' * (1 + len(sets) * len(crit)))
    for m in methods:
        cells = []
        for s in sets:
            for c, t in crit:
                if m not in res[s]:
                    cells.append('n/a'); continue
                rb = rate_at(res[s]['baseline'], c, t)
                if os.environ.get('REF') == 'min':   # the codec's STED search: best of keep 4 / 64 / 1024
                    cand = [rate_at(res[s][x], c, t) for x in ('baseline', 'keep64', 'keep1024') if x in res[s]]
                    cand = [x for x in cand if x is not None]
                    rb = min(cand) if cand else None
                rm = rate_at(res[s][m], c, t)
                if rm is None or rb is None:
                    cells.append('-')
                else:
                    cells.append(f'{rm/rb:.2f} ({rm:.2f})')
        print(f'| {m} | ' + ' | '.join(cells) + ' |')
    print()
    # criterion all three at once: the smallest swept rate that meets all three (interpolated per metric, max)
    if os.environ.get('KGCRIT'):
        return
    print('## Rate meeting all three (STED<=0.01, mean<=1 deg, p95<=3 deg): max of the three crossings (a criterion met at every swept point counts with the lowest swept rate)\n')
    print('| method | ' + ' | '.join(sets) + ' |'); print('|' + '---|' * (1 + len(sets)))
    for m in methods:
        cells = []
        for s in sets:
            if m not in res[s]:
                cells.append('n/a'); continue
            rs = [rate_bound(res[s][m], c, t) for c, t in crit]
            cells.append('-' if any(r is None for r in rs) else f'{max(rs):.3f}')
        print(f'| {m} | ' + ' | '.join(cells) + ' |')
    print()
    if '-full' in sys.argv:
        for s in sets:
            info = res[s]['_info']
            print(f'### {s} (V {info["V"]}, F {info["F"]}, D0 = {info.get("D0", info.get("D0_onegroup")):.5g}, the one-group step of KG 0.5 %; groups {info.get("G", 1)})\n')
            if res[s].get('trunc'):
                print('PCA truncation, float (no quantization):\n')
                print('| k | KG % | STED | normal mean | p95 |'); print('|---|---|---|---|---|')
            for r in res[s].get('trunc', []):
                print(f'| {r["k"]} | {r["kg"]:.4f} | {r["sted"]:.4f} | {r["nmean"]:.2f} | {r["np95"]:.2f} |')
            print()
            for m in methods:
                if m not in res[s]:
                    continue
                print(f'{m}:\n')
                print('| D/D0 | k (mean per group) | bpvf | KG % | STED | normal mean | p95 |'); print('|---|---|---|---|---|---|---|')
                for r in res[s][m]:
                    print(f'| {r["D_rel"]:.3f} | {r["k"]} | {r["bpvf"]:.4f} | {r["kg"]:.4f} | {r["sted"]:.4f} | '
                          f'{r["nmean"]:.2f} | {r["np95"]:.2f} |')
                print()


if __name__ == '__main__':
    main()
