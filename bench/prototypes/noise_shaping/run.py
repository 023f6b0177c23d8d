"""run.py NAME [method-spec ...]: curves of every method on one data set -> res_NAME.json"""
import sys, json, time, os
import numpy as np
from core import load, Mesh, Fit, Metrics, round_half_away
import methods as M

METHODS = {
    'baseline': (M.baseline, {}),
    'keep64': (M.baseline, dict(keep=64.0)),
    'step_a+0.5': (M.percomp_step, dict(alpha=0.5)),
    'step_a-0.5': (M.percomp_step, dict(alpha=-0.5)),
    'filt_pc2': (M.decoder_filter, dict(taps=2)),
    'filt_pc1': (M.decoder_filter, dict(taps=1)),
    'filt_pc4': (M.decoder_filter, dict(taps=4)),
    'filt_pos2': (M.decoder_filter, dict(taps=2, per_comp=False)),
    'filt_cot2': (M.decoder_filter, dict(taps=2, kind='cot')),
    'hp_b1_a1': (M.highpass, dict(beta=1.0, anchor_frac=0.01)),
    'hp_b1_a10': (M.highpass, dict(beta=1.0, anchor_frac=0.10)),
    'hp_b0.9': (M.highpass, dict(beta=0.9, anchor_frac=0.0)),
    'hp_b0.7': (M.highpass, dict(beta=0.7, anchor_frac=0.0)),
    'hp_b0.5': (M.highpass, dict(beta=0.5, anchor_frac=0.0)),
    'hp_cot_b1_a1': (M.highpass, dict(beta=1.0, anchor_frac=0.01, kind='cot')),
    'hpc_b1_a1': (M.highpass, dict(beta=1.0, anchor_frac=0.01, kind='cot')),
    'hpc_b1_a0.2': (M.highpass, dict(beta=1.0, anchor_frac=0.002, kind='cot')),
    'hpc_b1_a5': (M.highpass, dict(beta=1.0, anchor_frac=0.05, kind='cot')),
    'hpc_b0.97': (M.highpass, dict(beta=0.97, anchor_frac=0.0, kind='cot')),
    'hpc_b0.9': (M.highpass, dict(beta=0.9, anchor_frac=0.0, kind='cot')),
    'hpcq_b1_a1': (M.highpass, dict(beta=1.0, anchor_frac=0.01, kind='cot', cotq=1.0)),
    'hpcq_b1_a1_dd2': (M.highpass, dict(beta=1.0, anchor_frac=0.01, kind='cot', cotq=1.0, dd_scale=2.0)),
    'hpc_b1_a1_fps': (M.highpass, dict(beta=1.0, anchor_frac=0.01, kind='cot', fps=True)),
    'hpc_b1_a5_fps': (M.highpass, dict(beta=1.0, anchor_frac=0.05, kind='cot', fps=True)),
    'hpc_b1_a2_fps': (M.highpass, dict(beta=1.0, anchor_frac=0.02, kind='cot', fps=True)),
    'hpc_b1_a2_fps_skip0': (M.highpass, dict(beta=1.0, anchor_frac=0.02, kind='cot', fps=True, skip0=True)),
    'hpc_b1_a2_fps_as0.5': (M.highpass, dict(beta=1.0, anchor_frac=0.02, kind='cot', fps=True, anchor_step=0.5)),
    'hpcq8_b1_a2_fps': (M.highpass, dict(beta=1.0, anchor_frac=0.02, kind='cot', fps=True, cotq=0.125)),
    'nfc_1': (M.noise_feedback, dict(beta=1.0, kind='cot')),
    'nfc_0.97': (M.noise_feedback, dict(beta=0.97, kind='cot')),
    'nfc_0.9': (M.noise_feedback, dict(beta=0.9, kind='cot')),
    'nfc_1_a2': (M.noise_feedback, dict(beta=1.0, kind='cot', anchor_frac=0.02)),
    'nfp_0.9': (M.noise_feedback, dict(beta=0.9, kind='par')),
    'rdoc_mu1': (M.rdo_round, dict(mu=1.0, kind='cot')),
    'rdoc_mu0.1': (M.rdo_round, dict(mu=0.1, kind='cot')),
    'pyr_g1': (M.pyramid, dict(g=1.0)),
    'pyr_g1.41': (M.pyramid, dict(g=1.41)),
    'pyr_g2': (M.pyramid, dict(g=2.0)),
    'pyr_closed': (M.pyramid, dict(g=1.0, closed=True)),
    'pyrd_g1.41': (M.pyramid, dict(g=1.41, weights='dist')),
    'pyrd_g2': (M.pyramid, dict(g=2.0, weights='dist')),
    'hp2_orig_a2': (M.hp2, dict(geom='orig', j0=1)),
    'hp2_dec1_a2': (M.hp2, dict(geom='dec', j0=1)),
    'hp2_dec3_a2': (M.hp2, dict(geom='dec', j0=3)),
    'hp2_dec1_a2_cap3': (M.hp2, dict(geom='dec', j0=1, cap=3.0)),
    'hp2_dec3_a2_cap3': (M.hp2, dict(geom='dec', j0=3, cap=3.0)),
    'hp2_dec3_a1_cap3': (M.hp2, dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.01)),
    'hp2_dec3_a5_cap3': (M.hp2, dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.05)),
    'keep1024': (M.baseline, dict(keep=1024.0)),
    'filt_cotdec2': (M.decoder_filter, dict(taps=2, kind='cotdec')),
    'filt_cotdec2_k64': (M.decoder_filter, dict(taps=2, kind='cotdec', keep=64.0)),
    'hp2_dec3_a5_cap3_k64': (M.hp2, dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.05, keep=64.0)),
    'hp2_dec3_a2_cap3_k64': (M.hp2, dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.02, keep=64.0)),
    'bf2': (M.with_basis_factor(M.baseline, 2.0), {}),
    'bf4': (M.with_basis_factor(M.baseline, 4.0), {}),
    'bf8': (M.with_basis_factor(M.baseline, 8.0), {}),
    'bf16': (M.with_basis_factor(M.baseline, 16.0), {}),
    'bf4_k64': (M.with_basis_factor(M.baseline, 4.0), dict(keep=64.0)),
    'bf8_k64': (M.with_basis_factor(M.baseline, 8.0), dict(keep=64.0)),
    'bf4_hp2a5': (M.with_basis_factor(M.hp2, 4.0), dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.05)),
    'bf8_hp2a5': (M.with_basis_factor(M.hp2, 8.0), dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.05)),
    'bf4_filt': (M.with_basis_factor(M.decoder_filter, 4.0), dict(taps=2, kind='cotdec')),
    'bf2_k64': (M.with_basis_factor(M.baseline, 2.0), dict(keep=64.0)),
    'bf2_hp2a5': (M.with_basis_factor(M.hp2, 2.0), dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.05)),
    'bf2_hp2a5_k64': (M.with_basis_factor(M.hp2, 2.0), dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.05, keep=64.0)),
    'hp2_dec3_a10_cap3': (M.hp2, dict(geom='dec', j0=3, cap=3.0, anchor_frac=0.10)),
    'nf_0.5': (M.noise_feedback, dict(beta=0.5)),
    'nf_0.9': (M.noise_feedback, dict(beta=0.9)),
    'rdo_mu1': (M.rdo_round, dict(mu=1.0)),
    'rdo_mu0.1': (M.rdo_round, dict(mu=0.1)),
}


def main():
    name = sys.argv[1]
    which = sys.argv[2].split(',') if len(sys.argv) > 2 and sys.argv[2] != 'all' else list(METHODS)
    fstep = int(os.environ.get('FSTEP', '1'))
    npts = os.environ.get('DGRID', '-2,-1,0,1,2,3,4,5,6,7')
    A, T = load(name, frame_step=fstep)
    F, V, _ = A.shape
    t0 = time.time()
    mesh = Mesh(T, V); fit = Fit(A); met = Metrics(A, T)
    ctx = M.Ctx(fit, mesh, met)
    out_path = os.environ.get('OUT', f'res_{name}.json')
    res = json.load(open(out_path)) if os.path.exists(out_path) else {}
    # the KG-0.5 % step of the baseline (bisection on the exact error, no metrics)
    lo, hi = 1e-6, 10.0
    den = met.kg_den
    for it in range(40):
        D = np.sqrt(lo * hi)
        m, Wq, C, side = fit.quantized_model(D)
        Xr = fit.recon(m, Wq, round_half_away(C / D) * D)
        kg = 100 * np.sqrt(((Xr - fit.X) ** 2).sum()) / den
        if abs(kg - 0.5) < 0.002:
            break
        if kg > 0.5: hi = D
        else: lo = D
    D0 = float(D)
    res['_info'] = dict(V=V, F=F, frame_step=fstep, D0=D0, T=len(T))
    print(name, 'V', V, 'F', F, 'D0', D0, 'setup', round(time.time() - t0, 1), flush=True)
    grid = [D0 * 2 ** (-int(i) / 2) for i in npts.split(',')]
    if 'trunc' in which or which == list(METHODS):
        rows = []
        k0 = fit.k_for_step(D0)
        for kk in sorted(set([max(1, int(k0 * s)) for s in (0.25, 0.5, 0.75, 1, 1.5, 2, 3, 4)])):
            if kk > min(3 * F, V):
                continue
            Xr, bits, info = M.truncation(ctx, kk)
            r = met(fit.to_frames(Xr)); r.update(info); r['bpvf'] = None
            rows.append(r)
            print(' trunc', kk, {a: round(b, 4) for a, b in r.items() if isinstance(b, float)}, flush=True)
        res['trunc'] = rows
        json.dump(res, open(out_path, 'w'), indent=1)
    for mn in which:
        if mn == 'trunc':
            continue
        fn, kw = METHODS[mn]
        rows = []
        t1 = time.time()
        for D in grid:
            Xr, bits, info = fn(ctx, D, **kw)
            r = met(fit.to_frames(Xr))
            r.update(info); r['D'] = D; r['D_rel'] = D / D0; r['bpvf'] = bits / (V * F)
            rows.append(r)
            print(f' {mn:12s} D/D0 {D/D0:.3f} k {info["k"]:3d} bpvf {r["bpvf"]:.4f} kg {r["kg"]:.4f} '
                  f'sted {r["sted"]:.4f} n {r["nmean"]:.2f}/{r["np95"]:.2f}', flush=True)
        res[mn] = rows
        print(f' {mn} {time.time()-t1:.1f}s', flush=True)
        json.dump(res, open(out_path, 'w'), indent=1)


if __name__ == '__main__':
    main()
