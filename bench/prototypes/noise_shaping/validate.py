import sys, time, json
from core import *; from realcodec import *
out = {}
for name in sys.argv[1:]:
    A,T = load(name); F,V,_ = A.shape
    t=time.time(); mesh = Mesh(T, V); fit = Fit(A); met = Metrics(A, T)
    print(name, 'setup', round(time.time()-t,1), flush=True)
    def model(D):
        m, Wq, C, side = fit.quantized_model(D)
        Q = round_half_away(C / D).astype(np.int64)
        cb, ch = coeff_bits(Q, mesh)
        B = fit.to_frames(fit.recon(m, Wq, Q * D))
        r = met(B); r.update(D=D, k=Q.shape[1], bpvf=(cb+side)/(V*F), coef_bpvf=cb/(V*F), side_bpvf=side/(V*F), choice=ch[:8])
        return r
    # find D for KG 0.5 by bisection in log
    lo, hi = 1e-5, 1.0
    for it in range(22):
        D = np.sqrt(lo*hi); r = model(D)
        if r['kg'] > 0.5: hi = D
        else: lo = D
        if abs(r['kg']-0.5) < 0.005: break
    print('model', {k: (round(v,4) if isinstance(v,float) else v) for k,v in r.items()}, flush=True)
    for Dv in (D, D/3):
        rr, dec = real(A, T, max_groups=1, step=Dv)
        rm = model(Dv)
        print(f' step {Dv:.5g}: real bpvf_nc {rr["bpvf_nc"]:.4f} conn {rr["conn_bpvf"]:.3f} k {rr["groups"]} kg {rr["kg"]:.4f} sted {rr["sted"]:.4f}')
        print(f'            model bpvf {rm["bpvf"]:.4f} (coef {rm["coef_bpvf"]:.4f} side {rm["side_bpvf"]:.4f}) k {rm["k"]} kg {rm["kg"]:.4f} sted {rm["sted"]:.4f} n {rm["nmean"]:.2f}/{rm["np95"]:.2f}', flush=True)
        out[f'{name}@{Dv:.5g}'] = dict(real=rr, model={k:v for k,v in rm.items() if k!='choice'})
    rr, dec = real(A, T)
    print(' real default (groups):', rr['bpvf_nc'], rr['bpvf'], rr['kg'], rr['sted'], len(rr['groups']))
    out[f'{name}@default'] = dict(real=rr)
json.dump(out, open('validate_%s.json' % '_'.join(sys.argv[1:]), 'w'), indent=1)
