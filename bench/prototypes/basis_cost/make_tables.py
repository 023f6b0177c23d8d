"""make_tables.py NAME...: the tables of RESULTS.md from $BC_OUT/real_*.json and var_NAME.json"""
import os, sys, json, glob
out_dir = os.environ.get('BC_OUT', '/tmp/bc')
names = sys.argv[1:]
real = {}
for p in glob.glob(f'{out_dir}/real_*.json'):
    real.update(json.load(open(p)))
var = {n: json.load(open(f'{out_dir}/var_{n}.json')) for n in names if os.path.exists(f'{out_dir}/var_{n}.json')}

print('### Bit split at STED 0.01 (model, real labels, keep 64) and the real file at the visual default\n')
print('| set | V x F | groups (sum k) | real: whole file | real: segments | real: CONN | real: rest | model total | model basis | model mean | model coef | model labels | basis+mean share |')
print('|---|---|---|---|---|---|---|---|---|---|---|---|---|')
for n in names:
    r = real.get(n); v = var.get(n, {}).get('base', {}).get('sted')
    if not r or not v: continue
    b = v['bits']
    rest = r['bpvf'] - r['seg_bpvf'] - r['conn_bpvf']
    g = r['segments'][0]['groups']
    print(f"| {n} | {r['V']} x {r['F']} | {len(g)} ({sum(k for _, k in g)}) | {r['bpvf']:.3f} | {r['seg_bpvf']:.3f} | {r['conn_bpvf']:.3f} | {rest:.3f} | "
          f"{v['bpvf']:.3f} | {b['basis']:.3f} | {b['mean']:.3f} | {b['coef']:.3f} | {b['labels']:.3f} | {(b['basis'] + b['mean']) / v['bpvf']:.2f} |")
print()
tags = []
for n in var:
    for t in var[n]:
        if not t.startswith('_') and t not in tags: tags.append(t)
print('### Rate at STED 0.01 relative to the model baseline (model bpvf; normals mean / p95 at that point)\n')
print('| variant | ' + ' | '.join(var) + ' |')
print('|---|' + '---|' * len(var))
for t in tags:
    cells = []
    for n in var:
        row = var[n].get(t); base = var[n]['base']['sted']
        if not row or not row.get('sted'):
            cells.append('-'); continue
        s = row['sted']
        cells.append(f"{s['bpvf'] / base['bpvf']:.2f} ({s['bpvf']:.3f}; {s['nmean']:.2f}/{s['np95']:.2f})")
    print(f'| {t} | ' + ' | '.join(cells) + ' |')
print()
print('### Rate meeting all three (STED 0.01, normals 1 / 3 degrees), relative to the baseline meeting all three\n')
print('| variant | ' + ' | '.join(var) + ' |')
print('|---|' + '---|' * len(var))
for t in tags:
    cells = []
    for n in var:
        row = var[n].get(t); base = var[n]['base']
        if not row or 'all' not in row:
            cells.append('-'); continue
        cells.append(f"{row['all'] / base['all']:.2f} ({row['all']:.3f})")
    print(f'| {t} | ' + ' | '.join(cells) + ' |')

print('\n### Validation: the model against the real codec at the same step and labels (keep 64)\n')
print('| set | D | real segments bpvf | model bpvf | model / real | STED real / model | KG real / model | components real / model (sum) |')
print('|---|---|---|---|---|---|---|---|')
for p in sorted(glob.glob(f'{out_dir}/validate_*.json')):
    for key, r in json.load(open(p)).items():
        print(f"| {key.split('@')[0]} | {r['D']:.4g} | {r['real_seg_bpvf']:.3f} | {r['model_bpvf']:.3f} | {r['ratio']:.2f} | "
              f"{r['real_sted']:.4f} / {r['model_sted']:.4f} | {r['real_kg']:.3f} / {r['model_kg']:.3f} | {sum(r['real_k'])} / {sum(r['model_k'])} |")

print('\n### Real codec, visual default, cow with shorter long blocks (long_block_frames)\n')
print('| cow | segments | whole-file bpvf | STED | KG % | normals mean / p95 | groups per segment |')
print('|---|---|---|---|---|---|---|')
for key in ('cow', 'cow@lbf102', 'cow@lbf68', 'cow@lbf51'):
    r = real.get(key)
    if not r: continue
    print(f"| {key} | {len(r['segments'])} | {r['bpvf']:.3f} | {r['sted']:.4f} | {r['kg']:.3f} | {r['nmean']:.2f} / {r['np95']:.2f} | "
          f"{', '.join(str(len(s['groups'])) for s in r['segments'])} |")

BEST = os.environ.get('BEST', 'bf3').split(',')
print('\n### Projection to the real file: segments x (model ratio meeting all three criteria) + CONN + rest\n')
print('| set | real visual default bpvf | ' + ' | '.join(BEST) + ' |')
print('|---|---|' + '---|' * len(BEST))
for n in var:
    r = real.get(n)
    if not r: continue
    cells = []
    for t in BEST:
        row = var[n].get(t)
        if not row or 'all' not in row: cells.append('-'); continue
        ratio = row['all'] / var[n]['base']['all']
        cells.append(f"{r['seg_bpvf'] * ratio + (r['bpvf'] - r['seg_bpvf']):.3f} ({ratio:.2f})")
    print(f"| {n} | {r['bpvf']:.3f} | " + ' | '.join(cells) + ' |')
