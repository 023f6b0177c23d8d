import numpy as np, pystm
import pystm._encode as pe
pe._PARAMS['max_groups'] = pe.ParamInfo(1002, 'max_groups', 0, 256, 16)
pe._PARAMS['keep_factor'] = pe.ParamInfo(1001, 'keep_factor', 0, 1e9, 0)

def real(A, T, **kw):
    enc = pystm.encode(A, T, accept_miss=True, **kw)
    b = bytes(enc)
    r = pystm.open(b)
    dec = r.read() if callable(getattr(r,'read',None)) else None
    V, F = r.num_vertices, r.num_frames
    seg = r.segments[0]
    return dict(bytes=len(b), bpvf=8*len(b)/(V*F), bpvf_nc=8*(len(b)-r.connectivity_bytes)/(V*F),
                conn_bpvf=8*r.connectivity_bytes/(V*F), groups=[(g.num_vertices,g.num_components) for g in seg.groups],
                kg=r.stats.kg_percent, sted=r.stats.sted), dec
