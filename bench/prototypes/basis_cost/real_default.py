"""real_default.py NAME [NAME...]: the real codec (pystm) at the visual default: whole-file
bpvf, CONN bytes, groups (vertices, components), STED/KG/normals; saves the labels of
segment 0 to $BC_OUT/labels_NAME.npy (not in the repository).  With LBF=n also encodes
with long_block_frames=n."""
import os, sys, json, time
import numpy as np
import pystm
from bmodel import load
out_dir = os.environ.get('BC_OUT', '/tmp/bc')
res = {}
for name in sys.argv[1:]:
    A, T = load(name); F, V, _ = A.shape
    for lbf in [None] + [int(x) for x in os.environ.get('LBF', '').split(',') if x]:
        kw = {} if lbf is None else dict(long_block_frames=lbf)
        t = time.time()
        enc = pystm.encode(A, T, accept_miss=True, **kw)
        dt = time.time() - t
        b = bytes(enc); r = pystm.open(b)
        ne = enc.normal_error
        segs = [dict(frames=s.num_frames, bytes=s.bytes, groups=[(g.num_vertices, g.num_components) for g in s.groups],
                     sted=s.stats.sted, kg=s.stats.kg_percent) for s in r.segments]
        row = dict(V=V, F=F, bytes=len(b), bpvf=8 * len(b) / (V * F), conn_bpvf=8 * r.connectivity_bytes / (V * F),
                   seg_bpvf=8 * sum(s.bytes for s in r.segments) / (V * F), kg=r.stats.kg_percent, sted=r.stats.sted,
                   nmean=getattr(ne, 'mean', None), np95=getattr(ne, 'p95', None), segments=segs, secs=dt)
        key = name if lbf is None else f'{name}@lbf{lbf}'
        res[key] = row
        if lbf is None:
            np.save(f'{out_dir}/labels_{name}.npy', np.asarray(r.segment_labels(0)))
        print(key, json.dumps(row), flush=True)
json.dump(res, open(f'{out_dir}/real_{"_".join(sys.argv[1:])}.json', 'w'), indent=1)
