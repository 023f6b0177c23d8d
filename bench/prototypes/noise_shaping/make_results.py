import os
"""assemble RESULTS.md from RESULTS_head.md, RESULTS_body.md and the measured json files"""
import json, glob, os, subprocess, sys
import numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from report import rate_at, rate_bound

PY = sys.executable
env = dict(os.environ)
def rep(**kw):
    e = dict(env); e.update(kw)
    return subprocess.run([PY, 'report.py'] + (['-full'] if kw.get('FULL') else []), env=e,
                          capture_output=True, text=True, cwd=HERE).stdout

def strip_title(t):
    lines = t.strip().splitlines()
    out = []
    for l in lines:
        if l.startswith('## Rate needed') or l.startswith('Rate at which'):
            continue
        if l.startswith('## Rate meeting'):
            l = '**' + l[3:] + '**'
        out.append(l)
    return '\n'.join(out)

# merge extb_chicken into ext_chicken for the tables
if os.path.exists('extb_chicken.json') and os.path.exists('ext_chicken.json'):
    a = json.load(open('ext_chicken.json')); b = json.load(open('extb_chicken.json'))
    for k, v in b.items():
        if not k.startswith('_'):
            a[k] = v
    json.dump(a, open('ext_chicken_merged.json', 'w'), indent=1)

ONE = ('baseline,trunc,keep64,keep1024,step_a+0.5,step_a-0.5,bf2,filt_pc1,filt_pc2,filt_pc4,filt_pos2,filt_cot2,filt_cotdec2,'
       'hp_b1_a1,hp_b1_a10,hp_b0.9,hp_b0.7,hp_b0.5,hpc_b1_a0.2,hpc_b1_a1,hpc_b1_a5,hpc_b0.97,hpc_b0.9,hpcq_b1_a1,hpcq8_b1_a2_fps,'
       'hpc_b1_a1_fps,hpc_b1_a2_fps,hpc_b1_a5_fps,hpc_b1_a2_fps_skip0,hpc_b1_a2_fps_as0.5,'
       'hp2_orig_a2,hp2_dec1_a2,hp2_dec3_a2,hp2_dec3_a2_cap3,hp2_dec3_a1_cap3,hp2_dec3_a5_cap3,hp2_dec3_a5_cap3_k64,hp2_dec3_a2_cap3_k64,'
       'nf_0.5,nf_0.9,nfc_1,nfc_0.97,nfc_0.9,nfc_1_a2,nfp_0.9,rdo_mu1,rdo_mu0.1,rdoc_mu1,rdoc_mu0.1,pyr_g1,pyr_g1.41,pyr_g2,pyr_closed')
GRP = ('baseline,keep64,keep1024,bf2,bf4,bf8,bf16,bf2_k64,filt_cot2,filt_cotdec2,rdoc_mu1,nfc_0.9,hp2_dec3_a2_cap3,hp2_dec3_a5_cap3,'
       'hp2_dec3_a10_cap3,hp2_dec3_a5_cap3_k64,bf2_hp2a5,bf2_hp2a5_k64')

# one-group tables: ext_ files (+ horse's extra runs live in ext_horse-gallop.json already)
t_one = strip_title(rep(PREFIX='ext_', ONLY=ONE))
t_grp = strip_title(rep(PREFIX='grp_', ONLY=GRP))
t_grp_min = strip_title(rep(PREFIX='grp_', ONLY=GRP, REF='min'))

# gsweep
rows = []
for f in sorted(glob.glob('gsweep/grp_*.json')) + sorted(glob.glob('grp_*.json')):
    d = json.load(open(f)); name = os.path.basename(f)[4:].rsplit('_', 1)[0]; G = d['_info']['G']
    for m in ('baseline', 'hp2_dec3_a5_cap3', 'bf2_hp2a5'):
        if m in d:
            r1 = rate_at(d[m], 'sted', 0.01)
            rs = [rate_bound(d[m], c, t) for c, t in (('sted', 0.01), ('nmean', 1.0), ('np95', 3.0))]
            r3 = None if any(x is None for x in rs) else max(rs)
            rows.append((name, G, m, r1, r3))
rows.sort()
gs = ['| set | groups | method | bpvf at STED 0.01 | bpvf meeting all three |', '|---|---|---|---|---|']
seen = set()
for name, G, m, r1, r3 in rows:
    if (name, G, m) in seen: continue
    seen.add((name, G, m))
    gs.append(f'| {name} | {G} | {m} | {"-" if r1 is None else f"{r1:.3f}"} | {"-" if r3 is None else f"{r3:.3f}"} |')
t_gs = '\n\n' + '\n'.join(gs) + '\n'

# real codec
rp = json.load(open(glob.glob('real_points_*.json')[0]))
rt = []
for k, v in rp.items():
    name, mode = k.split(':')
    rt.append(f'| {name} | {mode} | {v["bpvf"]:.3f} | {v["bpvf_nc"]:.3f} | {v["kg"]:.3f} | {v["sted"]:.4f} | '
              f'{v["dec_nmean"]:.2f} / {v["dec_np95"]:.2f} | {len(v["groups"])} |')
body = open('RESULTS_body.md').read()
body = body.replace('TABLE_ONEGROUP', t_one).replace('TABLE_GROUPS_MIN', t_grp_min).replace('TABLE_GROUPS', t_grp)
body = body.replace('GSWEEP', t_gs).replace('REALTABLE', '\n'.join(rt))
app = '\n## Appendix A: every curve, one group (`ext_*.json`)\n\n' + rep(PREFIX='ext_', ONLY=ONE, FULL='1').split('### ', 1)[-1]
app = app.replace('\n' + app.split('\n')[2] if False else '', '')
APPA = 'baseline,trunc,keep64,keep1024,step_a-0.5,filt_cot2,filt_cotdec2,hp_b1_a10,hpc_b1_a2_fps,hp2_dec3_a5_cap3,hp2_dec3_a5_cap3_k64,nfc_0.9,rdoc_mu1,pyr_g1'
APPB = 'baseline,keep64,keep1024,bf2,bf2_k64,filt_cot2,rdoc_mu1,nfc_0.9,hp2_dec3_a5_cap3,bf2_hp2a5,bf2_hp2a5_k64'
full1 = rep(PREFIX='ext_', ONLY=APPA, FULL='1'); full1 = full1[full1.index('### '):] if '### ' in full1 else ''
full2 = rep(PREFIX='grp_', ONLY=APPB, FULL='1'); full2 = full2[full2.index('### '):] if '### ' in full2 else ''
app = ('\n## Appendix A: curves, one group (`ext_*.json`; every other method\'s curves are in the json files and the run logs)\n\n' + full1 +
       '\n## Appendix B: curves with the codec\'s groups (`grp_*.json`)\n\n' + full2)
open('RESULTS.md', 'w').write(open('RESULTS_head.md').read() + body + app)
print('written', len(open('RESULTS.md').read()))
