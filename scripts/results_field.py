"""The "field goals" section of docs/RESULTS.md (called by results_md.py):
every qfusion case of the stress studies against the three goals (no
undetected wrong fringe, every run within 5 sigma of its own velocity sigma
at every checkpoint, fused velocity RMS no larger than classical-only), and
the evidence for the scale-factor state's default."""

STUDIES = ('vibration', 'sled', 'scale-factor', 'jitter', 'fringe-drift')


def section_field(res, load, case_by_name, table, e):
    runs = load(res, 'stress_runs.json') or {}
    rows, ok_all = [], True
    for name in STUDIES:
        st = load(res, 'montecarlo_%s.json' % name)
        if st is None:
            continue
        for c in st['cases']:
            if c['mode'] != 'qfusion':
                continue
            cp = c['checkpoints'][-1]
            cl, fu = cp['classical']['velocity'], cp['fused']['velocity']
            pr = cp['predicted'].get('velocity_sigma')
            r = runs.get(name, {}).get(c['name'])
            wrong = c['fringes']['undetected_wrong']
            ok = wrong == 0 and fu <= cl and r is not None and r['over_5_sigma'] == 0
            ok_all = ok_all and ok
            rows.append(['%s, %s' % (name, c['name']), e(cl), e(fu), '%.2f' % (fu / cl), '%.2f' % (fu / pr) if pr else '—',
                         '%.2f' % r['worst_z'] if r else '—', '%d of %d' % (r['over_5_sigma'], r['checks']) if r else '—',
                         wrong, c['fringes']['rejected'], 'yes' if ok else '**no**'])
    if not rows:
        return []
    lines = ['## The field goals', '',
             'Every qfusion case of the stress studies (200 runs × 1000 s each). Goals: no undetected wrong fringe; in '
             'every run the fused velocity error at 10, 100, 500 and 1000 s within 5× that run\'s own velocity σ (the '
             'consistency propagator\'s, `fused_velocity_sigma` of `--keep-runs`); the fused velocity RMS at 1000 s '
             'no larger than classical-only. `scripts/stress_runs.py` reads the per-run rows; '
             '`tests/sim/test_stress.cpp` asserts the same on 20 runs per case, and that the resolver never '
             'under-states P(wrong) in any of them.', '',
             table(['case', 'v classical', 'v fused', 'fused / classical', 'fused / own σ', 'worst run |e|/σ',
                    'run-checkpoints > 5σ', 'undetected wrong', 'refused', 'goals met'], rows,
                   ['---'] + ['--:'] * 8 + ['---']), '',
             'All goals met.' if ok_all else '**Not all goals met** (rows marked no).', '',
             'How: the prior\'s variance carries every error it has (the signal the 200 Hz samples cannot resolve, '
             'stamp jitter × slope, the trigger\'s, an unmodelled scale factor; [method.md](method.md), "The prior\'s '
             'error budget"), so under vibration the shots the samples cannot predict are refused as ambiguous '
             'instead of locking the filter onto a wrong fringe, and the fused output stays the classical one with '
             'the last bias and an honestly growing σ (`kNoQuantumAiding` once no shot has been accepted for '
             '`timing.aiding_timeout_s`). The fringe offset and contrast are estimated online ("Fringe offset and '
             'contrast"). Before these (commit ae54d1a, the same studies): vibration fused 24.5 m/s (16.5× '
             'classical-only, 242 undetected wrong), jittered sled 0.262 (382), 100 ppm without the scale-factor '
             'state 0.409 (280), fringe drift 0.86–1.4 m/s.', '']
    lines += scale_factor_evidence(load, res, case_by_name, e)
    return lines


def scale_factor_evidence(load, res, case_by_name, e):
    pairs = []
    for name in ('sled', 'scale-factor'):
        st = load(res, 'montecarlo_%s.json' % name)
        if st is None:
            continue
        on, off = case_by_name(st, 'qfusion'), case_by_name(st, 'qfusion-nosf')
        if on and off:
            pairs.append((name, on['checkpoints'][-1]['fused']['velocity'], off['checkpoints'][-1]['fused']['velocity'],
                          on['fringes']['undetected_wrong'], off['fringes']['undetected_wrong']))
    if not pairs:
        return []
    txt = '; '.join('%s: %s with the state, %s without (%d and %d undetected wrong)' % (n, e(a), e(b), wa, wb)
                    for n, a, b, wa, wb in pairs)
    return ['**The scale-factor state is on by default in qfusion mode.** Fused velocity RMS at 1000 s, %s. Without '
            'the state the prior carries σ_s·|a| (σ_s = `filter.scale_factor_sigma0`, 1e-4 here), so no wrong fringe '
            'goes undetected at 100 ppm either, but the shots on the ±50 m/s² plateaus are refused or weighted down. '
            'With the state nothing is lost where there is no scale-factor error (the sled): it is the better '
            'choice in both cases.' % txt, '']
