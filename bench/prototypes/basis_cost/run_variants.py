"""run_variants.py NAME [variant-set]: rate at STED 0.01 (and at the normals' limits where
they bind) of every basis-cost variant, model of bmodel.py, the real codec's labels
($BC_OUT/labels_NAME.npy from real_default.py) -> $BC_OUT/var_NAME.json"""
import os, sys, json, time
import numpy as np
from bmodel import Setup, sted_crossing
out_dir = os.environ.get('BC_OUT', '/tmp/bc')
name = sys.argv[1]
which = sys.argv[2] if len(sys.argv) > 2 else 'all'
VARIANTS = [
    ('base', 'base', {}),
    ('bf1.5', 'base', dict(bf=1.5)), ('bf2', 'base', dict(bf=2.0)), ('bf3', 'base', dict(bf=3.0)),
    ('dct', 'dct', {}), ('dct_c2_f.25', 'dct', dict(c=2, f0=0.25)), ('dct_c4_f.25', 'dct', dict(c=4, f0=0.25)),
    ('dct_c2_f.125', 'dct', dict(c=2, f0=0.125)), ('dct_c4_f.5', 'dct', dict(c=4, f0=0.5)),
    ('union_ku1_mu', 'union', dict(ku=1, mu=True)), ('union_ku4_mu', 'union', dict(ku=4, mu=True)),
    ('union_r.75_mu', 'union', dict(ku=0.25, rfrac=0.75, mu=True)), ('union_r.5_mu', 'union', dict(ku=0.25, rfrac=0.5, mu=True)),
    ('resid_ku1', 'resid', dict(ku=1)),
    ('bf4', 'base', dict(bf=4.0)), ('bf6', 'base', dict(bf=6.0)),
    ('keep16', 'base', dict(keep=16.0)), ('keep256', 'base', dict(keep=256.0)), ('keep1024', 'base', dict(keep=1024.0)),
    ('bf3_keep256', 'base', dict(bf=3.0, keep=256.0)), ('bf3_keep16', 'base', dict(bf=3.0, keep=16.0)),
    ('oracle_free_basis', 'base', dict(oracle=True)), ('bf3_k32', 'base', dict(bf=3.0, _G=32)), ('oracle_k32', 'base', dict(oracle=True, _G=32)), ('kmeans32', 'base', dict(_G=32)),
    ('keepv16', 'base', dict(keepv=16.0)), ('keepv32', 'base', dict(keepv=32.0)), ('bf3_keepv32', 'base', dict(bf=3.0, keepv=32.0)),
    ('bf3_bfm3', 'base', dict(bf=3.0, bfm=3.0)), ('bfm3', 'base', dict(bfm=3.0)),
    ('bfs.5_8', 'base', dict(bfs=(0.5, 8.0), bf=1.0)), ('bfs.5_16_b2', 'base', dict(bfs=(0.5, 16.0), bf=2.0)),
    ('bfs1_32_b2', 'base', dict(bfs=(1.0, 32.0), bf=2.0)), ('bfs.5_8_b3', 'base', dict(bfs=(0.5, 8.0), bf=3.0)),
    ('bf3_k8', 'base', dict(bf=3.0, _G=8)), ('bf3_k16', 'base', dict(bf=3.0, _G=16)),
    ('two_r3', 'two', dict(r0=3)), ('two_r12', 'two', dict(r0=12)),
]
if os.environ.get('LAG'):   # the period found by period.py (horse-gallop: 24)
    L = int(os.environ['LAG'])
    VARIANTS += [(f'lag{L}', 'base', dict(lag=L)), (f'lag{L}_bf3', 'base', dict(lag=L, bf=3.0))]
path = f'{out_dir}/var_{name}.json'
res = json.load(open(path)) if os.path.exists(path) else {}
log = lambda s: print(s, flush=True)
lab = np.load(f'{out_dir}/labels_{name}.npy')
S = Setup(name, labels=lab)
D0 = res.get('_D0')
if D0 is None:   # a first step: STED roughly proportional to D; start from KG-like guess
    D0 = 0.002 * float(np.sqrt(((S.A - S.A.mean(1, keepdims=True)) ** 2).sum(2).mean())) / 0.25
def crossings(tag, variant, kw):
    global D0
    t = time.time()
    out, pts = sted_crossing(S, variant, D_start=D0, log=log, **kw)
    row = dict(sted=out)
    if out is not None:
        for crit, tgt in (('nmean', 1.0), ('np95', 3.0)):
            if out[crit] > tgt:
                o2, _ = sted_crossing(S, variant, target=tgt, D_start=out['D'] * tgt / out[crit], log=log, crit=crit, **kw)
                row[crit] = o2
        cands = [row[c]['bpvf'] for c in ('sted', 'nmean', 'np95') if c in row and row[c] is not None]
        row['all'] = max(cands)
    row['secs'] = time.time() - t
    return row
if which in ('all', 'var'):
    for tag, variant, kw in VARIANTS:
        if tag in res: continue
        log(f'{name} {tag}')
        if '_G' in kw:     # k-means with another number of groups
            kw = dict(kw); G = kw.pop('_G'); S.__init__(name, G=G)
        res[tag] = crossings(tag, variant, kw)
        if S.lab is not lab and not np.array_equal(S.lab, lab):
            S.__init__(name, labels=lab)
        if tag == 'base' and res[tag]['sted'] is not None:
            D0 = res['_D0'] = res[tag]['sted']['D']
        json.dump(res, open(path, 'w'), indent=1)
if which in ('all', 'groups'):
    from bmodel import kmeans_groups
    lab_real = S.lab
    for G in (1, 2, 4, 8, 16):
        tag = f'kmeans{G}'
        if tag in res: continue
        S.__init__(name, G=G)
        log(f'{name} {tag}')
        res[tag] = crossings(tag, 'base', {})
        res[tag]['sizes'] = [len(s.ids) for s in S.subs]
        json.dump(res, open(path, 'w'), indent=1)
