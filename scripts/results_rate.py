"""The classical rate against the vibration error (docs/RESULTS.md section
and its figure): the vibration study's qfusion cases at 200 Hz, 1 kHz and
4 kHz (same truth; the faster sensors with their anti-aliasing filter and
group delay), against the goals of the 4 kHz work: at 4 kHz the fused
velocity RMS at 1000 s within 2x the nominal figs6-8 qfusion figure with no
undetected wrong fringe; at 1 kHz no false lock (every run within 5 sigma of
its own velocity sigma) and fused no larger than classical-only.

Used by results_md.py (section_rate) and plot_results.py (fig_rate)."""

GOAL_FACTOR_4KHZ = 2.0


def rate_cases(study):
    """(rate_hz, case) for the qfusion cases of the vibration study, by rate."""
    out = []
    for c in study['cases']:
        if c['mode'] != 'qfusion' or not (c['name'] == 'qfusion' or c['name'].endswith('khz')):
            continue
        rate = c.get('scenario', {}).get('classical_rate_hz', study.get('rate_hz', 200.0))
        out.append((float(rate), c))
    return sorted(out, key=lambda rc: rc[0])


def nominal_fused(st68):
    for c in st68['cases']:
        if c['mode'] == 'qfusion' and c['name'] == 'qfusion':
            return c['checkpoints'][-1]['fused']['velocity']
    return None


def section_rate(res, load, table, e, fig):
    vib, st68 = load(res, 'montecarlo_vibration.json'), load(res, 'montecarlo_figs6-8.json')
    if vib is None or st68 is None:
        return []
    cases = rate_cases(vib)
    if len(cases) < 2:
        return []
    nominal = nominal_fused(st68)
    runs = load(res, 'stress_runs.json') or {}
    rows = []
    for rate, c in cases:
        sc = c.get('scenario', {})
        cp = c['checkpoints'][-1]
        cl, fu = cp['classical']['velocity'], cp['fused']['velocity']
        wrong = c['fringes']['undetected_wrong']
        r = runs.get('vibration', {}).get(c['name'])
        if rate >= 4000:
            goal = 'fused ≤ %s (2× nominal), 0 wrong' % e(GOAL_FACTOR_4KHZ * nominal)
            ok = nominal is not None and fu <= GOAL_FACTOR_4KHZ * nominal and wrong == 0
        elif rate >= 1000:
            goal = 'no run > 5σ, fused ≤ classical'
            ok = r is not None and r['over_5_sigma'] == 0 and fu <= cl
        else:
            goal = '—'
            ok = None
        aa = ('order %d at %.0f Hz, delay %.0f µs' % (sc['classical_aa_order'], sc['classical_aa_cutoff_hz'],
                                                       sc['classical_group_delay_s'] * 1e6)
              if sc.get('classical_aa_order') else 'ideal sampler')
        rows.append(['%s (%.0f Hz)' % (c['name'], rate), aa, e(cl), e(fu), '%.2f' % (fu / cl),
                     '%.2f' % r['worst_z'] if r else '—', wrong, c['fringes']['rejected'], goal,
                     '—' if ok is None else ('yes' if ok else '**no**')])
    static = load(res, 'montecarlo_figs6-8_4khz.json')
    static_lines = []
    if static is not None and nominal is not None:
        fu4 = nominal_fused(static)
        vib4 = [c for r, c in cases if r >= 4000]
        if fu4 is not None and vib4 and fu4 <= 1.5 * nominal:
            v4 = vib4[0]['checkpoints'][-1]['fused']['velocity']
            static_lines = [
                'Without vibration the 4 kHz sensor costs nothing: figs6-8\'s qfusion case at 4 kHz, the same '
                'sensor, gives %s m/s (%d runs; %.2f× the 200 Hz %s), because the window smoother weighs every '
                'sample that carries information about the window (docs/method.md, "The smoothed window '
                'prediction") and at a constant noise density the information below the dynamics\' 16 Hz is the '
                'same at every rate. Under vibration (%s m/s) the smoother\'s model does not hold, the cubic '
                'interpolation stands, and its white-noise factor Σw² = 2/(3T f_s) (2.6e-3 m/s² per shot at '
                '4 kHz) sets the figure.' % (e(fu4), static['cases'][0]['runs'], fu4 / nominal, e(nominal), e(v4)), '']
        elif fu4 is not None and vib4:
            v4 = vib4[0]['checkpoints'][-1]['fused']['velocity']
            static_lines = [
                'What sets the 4 kHz figure is the sensor\'s noise, not the vibration: figs6-8\'s qfusion case '
                '(no vibration) at 4 kHz, the same sensor, gives %s m/s (%d runs; %.2f× the 200 Hz %s), against %s '
                'under vibration. At a constant noise density the white noise the 2 ms window sees is '
                'σ²·Σw² with Σw² = 2/(3T f_s) for the triangular weights: σ = 1.4e-3·√20 = 6.3e-3 m/s² per sample '
                'and Σw² = 0.167 give 2.6e-3 m/s² per shot, where the 200 Hz sampler\'s interpolation between two '
                'samples gives about 1.1e-3 (Σw² ≈ 0.65). The bias is learned from those shots, so the fused '
                'velocity error grows by about that ratio.' %
                (e(fu4), static['cases'][0]['runs'], fu4 / nominal, e(nominal), e(v4)), '']
    return ['## The classical rate against vibration', '',
            'The vibration study\'s qfusion cases with the classical sensor at 200 Hz, 1 kHz and 4 kHz: the same '
            'truth (5–50 Hz tones, up to 5 m/s² in total) and seeds; the faster sensors have their anti-aliasing '
            'low-pass and group delay, which the engine is told (`engine.classical.group_delay_s`), and white '
            'noise at the same density (σ per sample ∝ √rate: the same physical sensor). At 200 Hz the 5 ms '
            'period is longer than the 2 ms window and the shots vibration moves are refused; with 8 or more '
            'samples in the window the prediction follows the vibration (cubic interpolation integrated against '
            'the sensitivity function, [method.md](method.md)). %d runs × 1000 s per case. Goals: at 4 kHz the fused '
            'velocity RMS within 2× the nominal figs6-8 qfusion figure, with no undetected wrong fringe; at 1 kHz no '
            'run beyond 5σ of its own velocity σ at any checkpoint, and fused no larger than classical-only.' %
            cases[0][1]['runs'], '',
            table(['case', 'classical sensor', 'v classical', 'v fused', 'fused / classical', 'worst run |e|/σ',
                   'undetected wrong', 'refused', 'goal', 'met'], rows, ['---', '---'] + ['--:'] * 6 + ['---', '---']),
            ''] + static_lines + [fig('rate_vibration.png', 'fused velocity error against the classical rate'), '']


def fig_rate(res, out, load_json, save, plt):
    import os
    vib = load_json(os.path.join(res, 'montecarlo_vibration.json'))
    st68 = load_json(os.path.join(res, 'montecarlo_figs6-8.json'))
    if vib is None or st68 is None:
        return []
    cases = rate_cases(vib)
    if len(cases) < 2:
        return []
    rates = [r for r, _ in cases]
    fused = [c['checkpoints'][-1]['fused']['velocity'] for _, c in cases]
    classical = [c['checkpoints'][-1]['classical']['velocity'] for _, c in cases]
    nominal = nominal_fused(st68)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.loglog(rates, classical, 's--', color='0.45', label='classical only')
    ax.loglog(rates, fused, 'o-', color='C0', label='qfusion, fused')
    if nominal is not None:
        ax.axhline(nominal, color='C2', lw=1, ls=':', label='nominal figs6-8 qfusion (no vibration)')
        ax.axhline(GOAL_FACTOR_4KHZ * nominal, color='C3', lw=1, ls='--', label='4 kHz goal: 2× nominal')
    static = load_json(os.path.join(res, 'montecarlo_figs6-8_4khz.json'))
    if static is not None and nominal_fused(static) is not None:
        ax.loglog([4000.0], [nominal_fused(static)], '*', ms=11, color='C1',
                  label='qfusion at 4 kHz without vibration (figs6-8)')
    ax.set_xticks(rates)
    ax.set_xticklabels(['%g' % r for r in rates])
    ax.set_xlabel('classical sample rate [Hz]')
    ax.set_ylabel('velocity RMS at 1000 s [m/s]')
    ax.set_title('Vibration study: the classical rate against the fused error')
    ax.legend(fontsize=8)
    return [save(fig, out, 'rate_vibration.png')]
