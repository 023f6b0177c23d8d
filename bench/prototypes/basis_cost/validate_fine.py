"""validate_fine.py NAME...: the model against the real codec at the fine step of STED 0.01:
pystm.encode(step=D, keep_factor=64) at the model's baseline D (var_NAME.json), the model
then run with the labels of that very file; bpvf of the segments (payload + records,
without CONN and header), STED, KG, components."""
import os, sys, json
import numpy as np
import pystm
import pystm._encode as pe
from bmodel import Setup
pe._PARAMS['keep_factor'] = pe.ParamInfo(1001, 'keep_factor', 0, 1e9, 0)
out_dir = os.environ.get('BC_OUT', '/tmp/bc')
res = {}
for name in sys.argv[1:]:
    D = json.load(open(f'{out_dir}/var_{name}.json'))['base']['sted']['D']
    S = Setup(name, G=1)
    A, T = S.A, S.T
    for Dv in (D, D * 1.5):
        enc = pystm.encode(A, T, step=Dv, keep_factor=64, accept_miss=True)
        b = bytes(enc); r = pystm.open(b)
        seg = r.segments[0]
        lab = np.asarray(r.segment_labels(0))
        S.__init__(name, labels=lab)
        m = S.run(Dv, 'base')
        V, F = S.V, S.F
        row = dict(D=Dv, real_seg_bpvf=8 * sum(s.bytes for s in r.segments) / (V * F), real_sted=seg.stats.sted,
                   real_kg=seg.stats.kg_percent, real_k=[g.num_components for g in seg.groups],
                   model_bpvf=m['bpvf'], model_sted=m['sted'], model_kg=m['kg'], model_k=m['ks'],
                   model_split={k: v / (V * F) for k, v in m['bits'].items()})
        row['ratio'] = row['model_bpvf'] / row['real_seg_bpvf']
        res[f'{name}@{Dv:.5g}'] = row
        print(name, json.dumps(row), flush=True)
json.dump(res, open(f'{out_dir}/validate_{"_".join(sys.argv[1:])}.json', 'w'), indent=1)
