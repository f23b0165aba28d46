"""Closer to the noise limit (docs/RESULTS.md section and its figure).

figs6-8's qfusion case three ways: with the interpolating window prediction
alone (`--no-window-smoother`), with the window smoother (the default), and
smoothed after the run (`--smooth`); against the limit of the window
prediction (scripts/window_limit.py) and the goals of that work (fused
velocity RMS at 1000 s <= 0.036 m/s, position <= 22 m, MC / own sigma in
0.9-1.1; the smoothed velocity at least 2x below the real-time one; the fused
Allan deviation <= 1.05x classical at every tau <= 40 s).

Used by results_md.py (section_limit) and plot_results.py (fig_limit)."""

GOAL_V = 0.036
GOAL_P = 22.0
GOAL_ALLAN = 1.05


def qcase(st):
    if st is None:
        return None
    for c in st['cases']:
        if c['mode'] == 'qfusion' and c['name'] == 'qfusion':
            return c
    return None


def at_end(c):
    cp = c['checkpoints'][-1]
    v, p = cp['fused']['velocity'], cp['fused']['position']
    return v, p, v / cp['predicted']['velocity_sigma'], cp['classical']['velocity']


def allan_ratio(allan, mode='qfusion', tau_max=41.0):
    if allan is None or mode not in allan.get('modes', {}):
        return None
    cl, fu = allan['classical'], allan['modes'][mode]['fused']
    worst = None
    for t, a, b in zip(cl['tau'], cl['adev'], fu['adev']):
        if t <= tau_max:
            r = b / a
            worst = (r, t) if worst is None or r > worst[0] else worst
    return worst


def limit_v(lim, v_interp, interp_mse):
    """The fused velocity the Wiener window would give, scaled from the
    interpolating run by the shot residual sqrt(sigma_q^2 + MSE)."""
    r = lim['rates']['200']
    sq = lim['sigma_q'] ** 2
    return v_interp * ((sq + r['wiener_scenario_phase']) / (sq + interp_mse)) ** 0.5, r


def section_limit(res, load, table, e, fig):
    st = qcase(load(res, 'montecarlo_figs6-8.json'))
    it = qcase(load(res, 'montecarlo_figs6-8_interp.json'))
    sm_st = load(res, 'montecarlo_figs6-8_smooth.json')
    sm = qcase(sm_st)
    lim = load(res, 'window_limit.json')
    allan = load(res, 'allan.json')
    if st is None or it is None:
        return []
    vs, ps, zs, vcl = at_end(st)
    vi, pi, zi, _ = at_end(it)
    rows = [['interpolating prediction (`--no-window-smoother`)', it['runs'], e(vi), e(pi), '%.2f' % zi, '—'],
            ['window smoother (default)', st['runs'], e(vs), e(ps), '%.2f' % zs,
             'v ≤ %g, p ≤ %g, 0.9–1.1: %s' % (GOAL_V, GOAL_P,
                                             'yes' if vs <= GOAL_V and ps <= GOAL_P and 0.9 <= zs <= 1.1 else '**no**')]]
    if sm is not None and 'smoothed' in sm:
        s = sm['smoothed']['checkpoints'][-1]
        vr, _, _, _ = at_end(sm)
        rows.append(['smoothed session (`--smooth`)', sm['smoothed']['runs'], e(s['velocity_rms']), e(s['position_rms']),
                     '%.2f' % (s['velocity_rms'] / s['velocity_sigma']),
                     'v ≤ real-time / 2 = %s: %s' % (e(vr / 2), 'yes' if s['velocity_rms'] <= vr / 2 else '**no**')])
    lines = ['## Closer to the noise limit', '',
             'figs6-8\'s qfusion case at 1000 s with the window prediction from the two samples around the window '
             '(the interpolating prediction), from the smoother over every sample that carries information about '
             'the window (docs/method.md, "The smoothed window prediction"), and smoothed after the run with the shots '
             'after each instant as well (docs/method.md, "Smoothing a recorded session"). MC / σ is the RMS over '
             'runs against the filter\'s own σ (the smoothed row: the smoother\'s). Classical-only: %s m/s.' % e(vcl),
             '', table(['figs6-8 qfusion, 1000 s', 'runs', 'v RMS [m/s]', 'p RMS [m]', 'v MC / σ', 'goal'], rows), '']
    if lim is not None:
        r = lim['rates']['200']
        v_lim, _ = limit_v(lim, vi, r['linear']['scenario_phase'])
        lines += ['**The limit** (`scripts/window_limit.py`, docs/method.md, "The limit of the window prediction"): '
                  'the best any estimator can do for the window acceleration from the classical samples is %s m/s² '
                  '(two-sided Wiener, %s with the samples up to the readout), against %s for the interpolation at '
                  'the scenario\'s window phase. With σ_q = %s per shot, scaling the interpolating run\'s velocity by '
                  'the shot residual √(σ_q² + MSE) puts the limit of the real-time fused velocity at about %s m/s: '
                  'the goal of %g m/s lies below it. The smoother reaches %s.' %
                  (e(r['wiener_scenario_phase'] ** 0.5, 3), e(r['causal_lookahead_latency'] ** 0.5, 3),
                   e(r['linear']['scenario_phase'] ** 0.5, 3), e(lim['sigma_q'], 3), e(v_lim), GOAL_V, e(vs)), '']
    w = allan_ratio(allan)
    if w is not None:
        lines += ['**Short-term stability** (`qfusion-sim allan`, the 6 h static run, defaults: window smoother, fringe '
                  'estimate held while the shots\' phases are alike, output blend `filter.output_bias_tau_s` = 100 s): '
                  'the fused Allan deviation is at most %.3f× the classical one for τ ≤ 40 s (at τ = %.3g s; goal '
                  '≤ %.2f×). The blend\'s trade-off curve: `scripts/allan_tradeoff.py`, figure below.' %
                  (w[0], w[1], GOAL_ALLAN), '']
    lines += [fig('noise_limit.png', 'figs6-8 qfusion: velocity and position RMS, interpolating, smoother, smoothed'), '']
    lines += [fig('allan_tradeoff.png', 'output blend: Allan ratio and velocity against its time constant'), '']
    return lines


def fig_limit(res, out, load_json, save, plt):
    import os
    st = qcase(load_json(os.path.join(res, 'montecarlo_figs6-8.json')))
    it = qcase(load_json(os.path.join(res, 'montecarlo_figs6-8_interp.json')))
    sm = qcase(load_json(os.path.join(res, 'montecarlo_figs6-8_smooth.json')))
    if st is None or it is None:
        return []
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0))
    for ax, q, unit in ((axes[0], 'velocity', 'm/s'), (axes[1], 'position', 'm')):
        ax.loglog(st['t_s'], st['rms']['classical'][q], color='0.5', ls='--', label='classical only')
        ax.loglog(it['t_s'], it['rms']['fused'][q], color='C1', label='fused, interpolating prediction')
        ax.loglog(st['t_s'], st['rms']['fused'][q], color='C0', label='fused, window smoother')
        ax.loglog(st['t_s'], st['predicted'][q + '_sigma'], color='C0', ls=':', lw=1, label='its own σ')
        if sm is not None and 'smoothed' in sm:
            ax.loglog(sm['t_s'], sm['smoothed']['rms'][q], color='C2', label='smoothed session')
        ax.set_xlabel('t [s]')
        ax.set_ylabel('%s RMS [%s]' % (q, unit))
        ax.grid(True, which='both', alpha=0.3)
    axes[0].axhline(GOAL_V, color='C3', lw=1, ls='--', label='goal at 1000 s')
    axes[1].axhline(GOAL_P, color='C3', lw=1, ls='--')
    axes[0].legend(fontsize=7)
    fig.suptitle('figs6-8 qfusion: closer to the noise limit')
    return [save(fig, out, 'noise_limit.png')]
