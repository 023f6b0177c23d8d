"""the real codec (pystm, all its defaults incl. k-means groups) at the default and at
target_sted 0.01: rates, KG, STED, normal error of the decoded animation"""
import sys, json, time
import numpy as np
from core import load, Metrics
from realcodec import real
out = {}
for name in sys.argv[1:]:
    A, T = load(name)
    met = Metrics(A, T)
    for label, kw in (('default', {}), ('sted0.01', dict(target_sted=0.01)), ('default_1group', dict(max_groups=1)),
                      ('sted0.01_1group', dict(target_sted=0.01, max_groups=1))):
        t = time.time()
        rr, dec = real(A, T, **kw)
        r = met(dec)
        rr.update({('dec_' + k): v for k, v in r.items()}); rr['secs'] = time.time() - t
        out[f'{name}:{label}'] = rr
        print(name, label, {k: (round(v, 4) if isinstance(v, float) else v) for k, v in rr.items() if k != 'groups'},
              'groups', len(rr['groups']), flush=True)
    json.dump(out, open('real_points_%s.json' % '_'.join(sys.argv[1:]), 'w'), indent=1)
