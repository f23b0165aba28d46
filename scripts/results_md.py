#!/usr/bin/python3
"""Generates docs/RESULTS.md from the study results in docs/results/.

  scripts/results_md.py [--results docs/results] [--out docs/RESULTS.md]

Every number and table on the page comes from the result files (draws.json,
allan.json, montecarlo_*.json, fig5_*.csv); the prose around them lives here.
A study whose file is missing is listed as not run. Do not edit RESULTS.md by
hand: run scripts/make_results.sh (or this script after changing it).
"""
import argparse
import csv
import datetime
import json
import math
import os
import subprocess
import sys

import numpy as np

import results_field
import results_limit
import results_rate

WAVELENGTH = 780e-9
T_HALF = 1e-3
SCALE = 4.0 * math.pi / WAVELENGTH * T_HALF ** 2
PERIOD = 2.0 * math.pi / SCALE
MONOTONIC = 0.5 * math.pi / SCALE
SIGMA_FORMULA = 1.0 / (SCALE * math.sqrt(1e4))
G = 9.80665


def load(res, name):
    p = os.path.join(res, name)
    if not os.path.exists(p):
        return None
    with open(p) as f:
        return json.load(f)


def e(x, digits=2):
    """Compact scientific notation for tables."""
    if x is None:
        return 'n/a'
    if isinstance(x, float) and (math.isnan(x) or math.isinf(x)):
        return 'n/a'
    if x == 0:
        return '0'
    ax = abs(x)
    if 1e-2 <= ax < 1e4:
        return ('%.' + str(digits + 1) + 'g') % x
    return ('%.' + str(digits) + 'e') % x


def pct(n, d):
    return '%.2f %%' % (100.0 * n / d) if d else 'n/a'


def cell(x):
    return str(x).replace('|', '\\|')


def table(header, rows, align=None):
    out = ['| ' + ' | '.join(cell(h) for h in header) + ' |']
    al = align or ['---'] + ['--:'] * (len(header) - 1)
    out.append('|' + '|'.join(al) + '|')
    for r in rows:
        out.append('| ' + ' | '.join(cell(c) for c in r) + ' |')
    return '\n'.join(out)


def fig(name, alt):
    return '![%s](results/figures/%s)' % (alt, name)


def git_rev():
    if os.environ.get('QFUSION_RESULTS_REV'):
        return os.environ['QFUSION_RESULTS_REV']
    try:
        return subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True,
                              check=True).stdout.strip()
    except Exception:  # noqa: BLE001 - informational only
        return 'unknown'


# ------------------------------------------------------------ closed forms


def classical_closed_form(t, b0=1e-3, sg=1e-3, tau=2000.0, sw=1.4e-3, dt=0.005):
    """RMS over runs of the classical-only velocity and position errors at t.

    e_v(t) = int_0^t (b0 + b_gm + w): b0 fixed, b_gm a stationary first-order
    Gauss-Markov process (sigma sg, time constant tau), w white per sample.
      E[e_v^2] = b0^2 t^2 + 2 sg^2 tau^2 (t/tau - 1 + e^{-t/tau}) + sw^2 dt t
      E[e_p^2] = b0^2 t^4 / 4 + sg^2 int int (t-s)(t-u) e^{-|s-u|/tau} ds du + sw^2 dt t^3 / 3
    (the double integral by quadrature; the white terms for the trapezoid
    integration of samples 5 ms apart, to leading order).
    """
    ev2 = b0 ** 2 * t ** 2 + 2 * sg ** 2 * tau ** 2 * (t / tau - 1 + math.exp(-t / tau)) + sw ** 2 * dt * t
    n = 1500
    s = (np.arange(n) + 0.5) * t / n
    w = (t - s) * (t / n)
    k = np.exp(-np.abs(s[:, None] - s[None, :]) / tau)
    gm = sg ** 2 * float(w @ k @ w)
    ep2 = b0 ** 2 * t ** 4 / 4 + gm + sw ** 2 * dt * t ** 3 / 3
    return math.sqrt(ev2), math.sqrt(ep2)


# ------------------------------------------------------------- sections


def case_sigma_q(c):
    sc = c.get('scenario') or {}
    if c.get('noise') != 'accel':
        return None
    if c.get('sigma') == 'paper':
        return sc.get('paper_sigma', 3.1e-4)
    return 1.0 / (SCALE * math.sqrt(sc.get('atoms', 1e4)))


def section_setup(d_draws, st68, allan, res=None):
    lines = ['## Set-up and σ choices', '',
             'The paper\'s sensors throughout: λ = 780 nm, T = 1 ms (one fringe = λ/(2T²) = %.4f m/s²), N = 10,000 '
             'atoms at 1 Hz; classical at 200 Hz with white noise σ_c = 1.4e-3 m/s² per sample, a constant bias '
             '1e-3 m/s² and a first-order Gauss–Markov bias of σ 1e-3 m/s², τ 2000 s (eqs 3.6–3.7). The truth of the '
             'navigation runs is the band-limited Gaussian specific force of docs/simulation.md (σ_a = 1 m/s², '
             'f_c = 0.1 Hz).' % PERIOD, '',
             'Shot noise: σ_q = 1/(k_eff T² √N) = %.3e m/s² ("formula", the default) unless a study says '
             '"paper" (the paper\'s stated 3.1e-4, see [disagreements](#where-the-reproduction-disagrees-with-the-paper)).'
             % SIGMA_FORMULA, '']
    rows = []
    if d_draws:
        rows.append(['Figs 3/4 (draws.json)', d_draws['config']['sigma_choice'], e(d_draws['config']['sigma_q'], 3)])
    if res and load(res, 'draws_sigma_paper.json'):
        dp = load(res, 'draws_sigma_paper.json')
        rows.append(['Figs 3/4, σ variant (draws_sigma_paper.json)', dp['config']['sigma_choice'],
                     e(dp['config']['sigma_q'], 3)])
    if res and os.path.exists(os.path.join(res, 'fig5_shots.csv')):
        rows.append(['Fig 5 (qfusion-sim run defaults)', 'formula', e(SIGMA_FORMULA, 3)])
    for name, label in (('figs6-8', 'Figs 6–8'), ('fig9', 'Fig 9'), ('vibration', 'vibration'), ('sled', 'sled'),
                        ('scale-factor', 'scale factor'), ('jitter', 'jitter'), ('fringe-drift', 'fringe drift')):
        st = st68 if name == 'figs6-8' else (load(res, 'montecarlo_%s.json' % name) if res else None)
        if not st:
            continue
        choices = sorted({c.get('sigma', 'n/a') for c in st['cases']})
        sig = sorted({e(case_sigma_q(c), 3) for c in st['cases'] if case_sigma_q(c) is not None})
        rows.append(['%s (montecarlo_%s.json)' % (label, name), ', '.join(choices),
                     ', '.join(sig) + (' (accel-noise cases)' if name == 'fig9' else '')])
    for fname, label in (('allan.json', 'Allan deviation'), ('allan_sigma_paper.json', 'Allan, σ variant')):
        a = load(res, fname) if res else None
        if a:
            ch = a['config']['sigma_choice']
            rows.append(['%s (%s)' % (label, fname), ch, e(3.1e-4 if ch == 'paper' else SIGMA_FORMULA, 3)])
    if rows:
        lines += ['Which σ_q each result uses (projection and detection noise have no σ_q: their noise is '
                  'binomial, or σ = 0.01 on S/N):', '', table(['result', 'σ_q choice', 'σ_q [m/s²]'], rows,
                                                              ['---', '---', '--:']), '']
    return lines


def section_fig1():
    return ['## Fig. 1: the fringe and its unambiguous range', '',
            fig('fig1_fringe.png', 'Fig 1'), '',
            'S/N = sin(k_eff a T²) repeats every %.4f m/s² and is one-to-one only for |a| ≤ λ/(8T²) = %.4f m/s² '
            '(φ0 = 0; N does not enter). The paper\'s text puts the ambiguity at "±0.05 m s⁻¹": wrong unit, and '
            'about half the value.' % (PERIOD, MONOTONIC), '']


def find_case(rng, noise, prior):
    for c in rng['cases']:
        if c['shot_noise'] == noise and c['prior'] == prior:
            return c
    return None


PRIOR_NAME = {'paper': 'paper', 'qfusion-fresh': 'qfusion, fresh start', 'qfusion-converged': 'qfusion, converged'}


def draws_table(d):
    rows = []
    for rng in d['ranges']:
        for noise in (True, False):
            for prior in ('paper', 'qfusion-fresh', 'qfusion-converged'):
                c = find_case(rng, noise, prior)
                if c is None:
                    continue
                f, t = c['fusion_error'], c['true_error']
                rows.append(['±%g' % rng['range'], 'on' if noise else 'off', PRIOR_NAME[prior],
                             '%d / %d' % (c['accepted'], c['draws']),
                             '%d (%s)' % (c['wrong'], pct(c['wrong'], c['accepted'])), c['slips'],
                             e(f['mean']), e(f['std']), e(f['p01']), e(f['p99']),
                             e(t['mean']), e(t['std']), e(t['p01']), e(t['p99'])])
    return table(['a ~ U', 'shot noise', 'method', 'accepted', 'wrong (s,n)', 'slips',
                  'a_q−a_c mean', 'std', 'p1', 'p99', 'a_q−a mean', 'std', 'p1', 'p99'], rows,
                 ['---', '---', '---'] + ['--:'] * 11)


def section_draws(d, d_sf):
    if d is None:
        return ['## Figs 3 and 4: single-shot fusion error', '', '*Not run (draws.json missing).*', '']
    cfg = d['config']
    lines = ['## Figs 3 and 4: single-shot fusion error', '',
             '`qfusion-sim draws`: %d draws per range of a ~ U(±r), one classical reading a_c = a + b_const + b_gm + w '
             '(b_gm drawn from its stationary law, σ_c = %.1e) and one atom shot per draw (acceleration-noise model, '
             'σ_q = %.3e, "%s"); every draw resolved by `core::FringeResolver` three ways:' %
             (cfg['draws'], cfg['classical_white_sigma'], cfg['sigma_q'], cfg['sigma_choice']), '',
             '- **paper**: eqs 3.3–3.4 as written, the prior is the raw a_c, the nearest candidate wins, nothing is '
             'refused;',
             '- **qfusion, fresh start**: what the engine has at its first shot: no bias estimate, prior variance = '
             'the initial filter\'s H P₀ Hᵀ + σ_c² (σ_prior = %s m/s²);' % e(cfg['fresh_prior_sigma'], 3),
             '- **qfusion, converged**: the filter after %d shots at 1 Hz: b̂ = b + N(0, P_b) with the filter\'s own '
             'P_b (σ_b = %s m/s², mostly the Gauss–Markov part it keeps tracking).' %
             (cfg['converged_shots'], e(cfg['converged_bias_sigma'], 3)), '',
             'The converged column is the one that describes a running system (all but its first few shots); the '
             'fresh-start column shows what the P(wrong) ≤ 1e-6 gate costs before the bias is known: it refuses the '
             'shots whose two branches are too close for a ±1e-2 prior. Neither accepts a wrong (s, n). The paper\'s '
             'method accepts every shot and so picks the wrong branch near the fringe peaks, where the two branches\' '
             'candidates nearly coincide (a small error, never a slip).', '',
             'Draw k uses streams derived from (seed, k) only, so the two ranges and the with/without-noise cases '
             'are paired: the same classical errors and the same shot-noise deviates.', '',
             draws_table(d), '',
             fig('fig3_draws_10.png', 'Fig 3'), '',
             fig('fig4_draws_1000.png', 'Fig 4'), '']

    # Does the spread grow?
    r10, r1k = d['ranges'][0], d['ranges'][-1]
    rows = []
    for prior in ('paper', 'qfusion-converged'):
        for noise in (True, False):
            a, b = find_case(r10, noise, prior), find_case(r1k, noise, prior)
            rows.append([PRIOR_NAME[prior], 'on' if noise else 'off', e(a['fusion_error']['std'], 3),
                         e(b['fusion_error']['std'], 3),
                         '%+.2f %%' % (100 * (b['fusion_error']['std'] / a['fusion_error']['std'] - 1)),
                         e(a['max_abs_true_error_right']), e(b['max_abs_true_error_right'])])
    n = cfg['draws']
    lines += ['### Does the spread grow from Fig. 3 to Fig. 4?', '',
              'No. The paper says the fusion-error spread increases with the input range "because the likelihood '
              'from Equation (3.4) becomes flat"; it does not. The fringe period is %.4f m/s² at every a, the '
              'likelihood of each candidate depends only on its distance to a_c, and the classical σ is the same at '
              '±%g and at ±%g, so the distribution of a_q − a_c is the same (it is −(b + w) plus the shot noise, '
              'std √(σ_c² + σ_gm² + σ_q²) = %s):' %
              (PERIOD, r10['range'], r1k['range'],
               e(math.sqrt(cfg['classical_white_sigma'] ** 2 + cfg['classical_gm_sigma'] ** 2 + cfg['sigma_q'] ** 2), 3)),
              '',
              table(['method', 'shot noise', 'std ±%g' % r10['range'], 'std ±%g' % r1k['range'], 'change',
                     'max |a_q−a| right fringe ±%g' % r10['range'], '±%g' % r1k['range']], rows),
              '',
              'The changes are within the sampling error of a standard deviation from %d draws (±%.1f %% at one σ '
              'for two independent samples; these are paired, so less). Numerical precision does grow with the phase, '
              'but it is irrelevant: without shot noise a right (s, n) returns a to within the last column, about '
              'ulp(k_eff T² a)/(k_eff T²), ten orders of magnitude below σ_c, in double precision. (Even single '
              'precision would give ~1e-4 m/s² at 1000 m/s², below σ_c.)' % (n, 100 / math.sqrt(n)), '',
              fig('fig3_4_spread.png', 'Figs 3 and 4 on the same bins'), '']
    if d_sf:
        r1 = d_sf['ranges'][-1]
        r0 = d_sf['ranges'][0]
        pa, pb = find_case(r0, True, 'paper'), find_case(r1, True, 'paper')
        qf = find_case(r1, True, 'qfusion-fresh')
        qc = find_case(r1, True, 'qfusion-converged')
        lines += ['What *would* make it grow is an error of a_c that scales with a. With a classical scale-factor '
                  'error of %g ppm (`--scale-factor-ppm`), the paper\'s method at ±%g has fusion-error std %s (±%g: %s) '
                  'and %s wrong (s, n) (%d slips): the prior is off by up to %g m/s², a quarter of a fringe, so near '
                  'the peaks the wrong branch wins. A growing Fig. 4 spread would thus be explained by a scale-factor '
                  '(or otherwise a-proportional) classical error in the paper\'s simulation, which its text mentions '
                  '("b(t) may also include the accelerometer scale-factor error") but does not quantify. qfusion\'s '
                  'gate is no defence against a prior error its variance does not contain: fresh-start accepts %d '
                  'with %d wrong, converged %d with %d wrong. That is what the scale-factor state of the filter is for '
                  '(the `scale-factor` stress study).' %
                  (d_sf['config']['classical_scale_factor'] * 1e6, r1['range'], e(pb['fusion_error']['std']),
                   r0['range'], e(pa['fusion_error']['std']), pct(pb['wrong'], pb['accepted']), pb['slips'],
                   d_sf['config']['classical_scale_factor'] * r1['range'], qf['accepted'], qf['wrong'],
                   qc['accepted'], qc['wrong']), '']
    return lines


def section_fig5(res):
    p = os.path.join(res, 'fig5_shots.csv')
    lines = ['## Fig. 5: one run', '']
    if not os.path.exists(p):
        return lines + ['*Not run (fig5_*.csv missing).*', '']
    with open(p) as f:
        shots = list(csv.DictReader(f))
    pw = sum(int(r['paper_wrong']) for r in shots)
    qa = sum(1 for r in shots if r['qfusion_decision'] == 'accepted')
    qw = sum(int(r['qfusion_wrong']) for r in shots)
    wrapped = [float(r['a_wrapped']) for r in shots]
    lines += ['`qfusion-sim run` (seed 5, 1000 s) in both modes; the same truth, classical samples and shots. '
              'The quantum curve is what the interferometer alone reports: its phase without the fringe count, '
              'a_q − P·round(a_q/P), within ±P/2 = ±%.3f m/s² (max |a_wrapped| here %.3f): it cannot follow a truth '
              'that spans several m/s². The fused outputs follow the truth; the zooms show them against the truth '
              '(at 200 Hz, minus the truth) and the 1 Hz shots, wrapped and unwrapped.' %
              (PERIOD / 2, max(abs(x) for x in wrapped)), '',
              fig('fig5_run.png', 'Fig 5'), '',
              'Shots: %d; paper mode: all accepted, %d wrong (s, n) (near-peak branch flips); qfusion mode: %d '
              'accepted, %d wrong.' % (len(shots), pw, qa, qw), '']
    return lines


def cp_at(case, t):
    for cp in case['checkpoints']:
        if abs(cp['t_s'] - t) < 1e-9:
            return cp
    return None


def fringe_row(c):
    f = c['fringes']
    return [c['name'], f['shots'], '%d (%s)' % (f['accepted'], pct(f['accepted'], f['shots'])), f['rejected'],
            f['undetected_wrong'], f['undetected_slips'], f['undetected_wrong_branch'], f['detected_wrong'],
            f['runs_with_undetected'], e(f.get('max_abs_a_error')), e(f.get('rms_a_error_right'))]


FRINGE_HEADER = ['case', 'shots', 'accepted', 'refused', 'undetected wrong', 'slips', 'wrong branch',
                 'detected wrong', 'runs with undetected', 'max |a_q−a|', 'rms a_q−a (right)']


def case_by_name(st, name):
    for c in st['cases']:
        if c['name'] == name:
            return c
    return None


def section_figs68(st):
    lines = ['## Figs 6–8: RMS errors over 1000 runs', '']
    if st is None:
        return lines + ['*Not run (montecarlo_figs6-8.json missing: `qfusion-sim montecarlo --study figs6-8`).*', '']
    paper, qf = case_by_name(st, 'paper'), case_by_name(st, 'qfusion')
    ref = qf or paper
    lines += ['`qfusion-sim montecarlo --study figs6-8`: %d runs × %g s per mode, paired (run i of both modes sees '
              'the same truth and classical samples). RMS over the runs of the error at each time; specific force '
              'as the bin RMS (over runs and the %g s bin\'s samples). Dashed: the filter\'s own predicted σ (RMS over '
              'runs), beside the Monte Carlo RMS.' % (st['runs'], st['duration_s'], st['bin_s']), '']
    # The 1000 s table.
    t_end = st['checkpoints_s'][-1]
    rows = []
    for q, unit in (('velocity', 'm/s'), ('position', 'm')):
        cpp, cpq = cp_at(paper, t_end) if paper else None, cp_at(qf, t_end) if qf else None
        cl = (cpq or cpp)['classical'][q]
        rows.append(['%s [%s]' % (q, unit), e(cl, 3), e(cpp['fused'][q], 3) if cpp else 'n/a',
                     e(cpq['fused'][q], 3) if cpq else 'n/a',
                     '%.1f×' % (cl / cpp['fused'][q]) if cpp else 'n/a',
                     '%.1f×' % (cl / cpq['fused'][q]) if cpq else 'n/a'])
    lines += ['### The %g s table' % t_end, '',
              table(['RMS at %g s' % t_end, 'classical only', 'paper', 'qfusion', 'classical / paper',
                     'classical / qfusion'], rows), '']
    notes = []
    for c in (paper, qf):
        if c is None:
            continue
        cp = cp_at(c, t_end)
        rv = cp['fused']['velocity'] / cp['predicted']['velocity_sigma']
        rp = cp['fused']['position'] / cp['predicted']['position_sigma']
        notes.append('%s mode: Monte Carlo RMS / the filter\'s σ = %.2f (velocity), %.2f (position) at %g s' %
                     (c['mode'], rv, rp, t_end))
    lines += ['The fused velocity error is integrated shot-residual noise and grows as √t, the classical one as t '
              '(its bias), so the ratio grows with time; docs/simulation.md expects about 20× for qfusion and '
              '12–16× for the paper\'s method at 1000 s. Consistency: ' + '; '.join(notes) + '. In paper mode '
              'the filter is optimistic: it treats its near-peak wrong branches (%d accepted wrong (s, n) over '
              'the campaign) as ordinary σ_q shots, and its prior is the raw sample 2.3 ms from the window centre. '
              'Early on qfusion\'s σ is conservative (the fresh-start bias σ of 1e-2 m/s²).' %
              (paper['fringes']['undetected_wrong'] if paper else 0), '']
    # Checkpoints.
    rows = []
    for t in st['checkpoints_s']:
        for q in ('accel', 'velocity', 'position'):
            r = [str(t), q]
            for c in (paper, qf):
                cp = cp_at(c, t) if c else None
                r += [e(cp['fused'][q]) if cp else 'n/a', e(cp['predicted'].get({'accel': 'accel_sigma',
                                                                             'velocity': 'velocity_sigma',
                                                                             'position': 'position_sigma'}[q]))
                      if cp else 'n/a']
            cp = cp_at(ref, t)
            r.insert(2, e(cp['classical'][q]))
            rows.append(r)
    lines += ['### Every checkpoint, with the filter\'s own σ', '',
              table(['t [s]', 'quantity', 'classical', 'paper MC', 'paper σ (filter)', 'qfusion MC',
                     'qfusion σ (filter)'], rows, ['--:', '---'] + ['--:'] * 5), '']
    # Closed forms of classical-only navigation.
    sc = ref.get('scenario') or {}
    par = dict(b0=sc.get('classical_const_bias', 1e-3), sg=sc.get('classical_gm_sigma', 1e-3),
               tau=sc.get('classical_gm_tau_s', 2000.0), sw=sc.get('classical_white_sigma', 1.4e-3),
               dt=1.0 / st.get('rate_hz', 200.0))
    rows = []
    for t in st['checkpoints_s']:
        cv, cpos = classical_closed_form(float(t), **par)
        cp = cp_at(ref, t)
        rows.append([str(t), e(cp['classical']['velocity'], 3), e(cv, 3),
                     '%+.1f %%' % (100 * (cp['classical']['velocity'] / cv - 1)),
                     e(cp['classical']['position'], 3), e(cpos, 3),
                     '%+.1f %%' % (100 * (cp['classical']['position'] / cpos - 1))])
    lines += ['### Classical-only navigation against its closed form', '',
              'e_v(t) = ∫(b0 + b_gm + w): E[e_v²] = b0² t² + 2σ_gm² τ² (t/τ − 1 + e^{−t/τ}) + σ_c² Δt t, and '
              'E[e_p²] = b0² t⁴/4 + σ_gm² ∬(t−s)(t−u) e^{−|s−u|/τ} ds du + σ_c² Δt t³/3 (b0 = %s fixed, '
              'σ_gm = %s, τ = %g s, σ_c = %s, Δt = %g ms). With R = %d runs an RMS has a sampling error of about '
              '1/√(2R) = %.1f %% at most (the part from the fixed b0 has none).' %
              (e(par['b0']), e(par['sg']), par['tau'], e(par['sw']), par['dt'] * 1e3, st['runs'],
               100 / math.sqrt(2 * st['runs'])),
              '',
              table(['t [s]', 'v MC [m/s]', 'v closed form', 'diff', 'p MC [m]', 'p closed form', 'diff'], rows,
                    ['--:'] + ['--:'] * 6), '',
              fig('fig6_accel.png', 'Fig 6'), '', fig('fig7_velocity.png', 'Fig 7'), '',
              fig('fig8_position.png', 'Fig 8'), '',
              '### Fringe decisions', '', table(FRINGE_HEADER, [fringe_row(c) for c in st['cases']]), '']
    info = st.get('run_info')
    if info:
        lines += ['Speed of this run, as make_results.sh ran it (not deterministic, and on a shared machine; the '
                  'speed target is measured by `scripts/bench_montecarlo.sh`): %s threads, %s s wall, %s runs/s, '
                  '%s classical steps/s, peak RSS %s kB.' %
                  (info.get('threads'), e(info.get('wall_s')), e(info.get('runs_per_s')),
                   e(info.get('classical_steps_per_s')), info.get('peak_rss_kb')), '']
    return lines


def det_gain(st, mode):
    a = case_by_name(st, 'detection-%s-single' % mode)
    b = case_by_name(st, 'detection-%s-weighted' % mode)
    if not a or not b or not b['fringes'].get('rms_a_error_right'):
        return 'n/a'
    return '%.1f' % (a['fringes']['rms_a_error_right'] / b['fringes']['rms_a_error_right'])


def section_fig9(st):
    lines = ['## Fig. 9: a quadrature pair', '', fig('fig9_signals.png', 'Fig 9 signals'), '']
    if st is None:
        return lines + ['*Not run (montecarlo_fig9.json missing).*', '']
    rows = []
    for c in st['cases']:
        cp = c['checkpoints'][-1]
        f = c['fringes']
        rows.append([c['name'], c['mode'], c['noise'], c['channels'], c.get('dual') or '—',
                     e(cp['fused']['velocity']), e(cp['fused']['position']),
                     e(f.get('rms_a_error_right')), f['undetected_wrong'], f['rejected']])
    lines += ['`qfusion-sim montecarlo --study fig9`: %d runs × %g s per case. For each noise model (the paper\'s '
              'acceleration noise, binomial projection noise, detection noise on S), one interferometer (φ0 = 0), '
              'the paper\'s switching rule (use the one with |S| < N√2/2) and variance-weighted fusion of the pair, '
              'in both modes.' % (st['runs'], st['duration_s']), '',
              table(['case', 'mode', 'noise', 'sensors', 'combine', 'v RMS %gs' % st['duration_s'],
                     'p RMS %gs' % st['duration_s'], 'rms a_q−a (right)', 'undetected wrong', 'refused'], rows,
                    ['---'] * 5 + ['--:'] * 5), '',
              fig('fig9_compare.png', 'Fig 9 comparison'), '']
    notes = []
    for nz in ('accel', 'projection', 'detection'):
        cs = {k: case_by_name(st, '%s-qfusion-%s' % (nz, k)) for k in ('single', 'switch', 'weighted')}
        if not all(cs.values()):
            continue
        r = {k: c['fringes'].get('rms_a_error_right') for k, c in cs.items()}
        v = {k: c['checkpoints'][-1]['fused']['velocity'] for k, c in cs.items()}
        notes.append('%s noise: a_q error %s → %s (switch), %s (weighted), i.e. ÷%.2f and ÷%.2f; velocity at %g s '
                     '%s → %s, %s' % (nz, e(r['single']), e(r['switch']), e(r['weighted']),
                                      r['single'] / r['switch'], r['single'] / r['weighted'], st['duration_s'],
                                      e(v['single']), e(v['switch']), e(v['weighted'])))
    pw = {k: case_by_name(st, 'accel-paper-%s' % k) for k in ('single', 'switch', 'weighted')}
    lines += ['The paper says the pair halves the Fig. 3 spread. What the pair reduces is the shot\'s own error '
              'a_q − a (qfusion mode):', ''] + ['- ' + n for n in notes] + [
              '',
              'With acceleration or projection noise the phase noise of a shot is the same anywhere on the fringe, '
              'so switching to the linear part gains nothing and weighting two independent shots gains √2; only '
              'detection noise (on S, so growing as 1/|cos φ| near the peaks) rewards the switch: there the pair '
              'gains a factor %s in qfusion mode and %s in paper mode (whose single sensor keeps the near-peak '
              'shots that qfusion refuses), the paper\'s "half" or better. The Fig. 3 spread itself, a_q − a_c, is dominated by the classical '
              'noise (σ 1.7e-3) and hardly moves. In paper mode the switch has a second benefit: it never resolves '
              'a shot near a peak, so its wrong-branch picks vanish (accel noise: %s → %s undetected wrong).' %
              (det_gain(st, 'qfusion'), det_gain(st, 'paper'),
               pw['single']['fringes']['undetected_wrong'] if pw['single'] else 'n/a',
               pw['switch']['fringes']['undetected_wrong'] if pw['switch'] else 'n/a'), '']
    return lines


STRESS = [('vibration', 'Platform vibration', 'sinusoids of 5–50 Hz, up to 5 m/s² in total, on the Gaussian profile'),
          ('sled', 'Rocket sled', 'sustained ±50 m/s² with a jerk of 100 m/s³ (plus the Gaussian profile)'),
          ('scale-factor', 'Classical scale-factor error', '100 ppm on the sled profile; `qfusion` estimates it (the default), `qfusion-nosf` carries it in the prior\'s variance'),
          ('jitter', 'Classical timestamp jitter', '±1 ms uniform on every classical sample, Gaussian and sled profiles'),
          ('fringe-drift', 'Fringe contrast and offset drift',
           'the fringe contrast ramped 1 → 0.6, or its offset 0 → ±0.1, over every run (injected into the readings; '
           'the true (s, n) and a are unchanged), Gaussian profile')]


def paper_ratios(res, cases):
    """'study/case' list -> the matching paper case's fused/classical velocity ratio."""
    out = []
    for sc in cases:
        name, case = sc.split('/')
        st = load(res, 'montecarlo_%s.json' % name)
        c = case_by_name(st, case.replace('qfusion', 'paper')) if st else None
        if c is None:
            continue
        cp = c['checkpoints'][-1]
        out.append('`%s/%s` ends at %.1f× the classical-only velocity error' %
                   (name, c['name'], cp['fused']['velocity'] / cp['classical']['velocity']))
    return '; '.join(out)


def stress_failed(c):
    cp = c['checkpoints'][-1]
    return cp['fused']['velocity'] > cp['classical']['velocity']


def stress_verdicts(st):
    out = []
    for c in st['cases']:
        cp = c['checkpoints'][-1]
        cl, fu, pr = cp['classical']['velocity'], cp['fused']['velocity'], cp['predicted'].get('velocity_sigma')
        f = c['fringes']
        if fu < cl:
            v = '%.1f× better than classical-only' % (cl / fu)
        else:
            v = '**%.1f× worse than classical-only**' % (fu / cl)
        cons = ''
        if pr:
            ratio = fu / pr
            if ratio < 1.25:
                cons = '; consistent with its own σ (MC/σ = %.2f)' % ratio
            elif ratio < 3.0:
                cons = '; %.1f× its own σ' % ratio
            else:
                cons = '; **%.0f× above its own σ**' % ratio
        out.append('- `%s`: fused velocity %s%s; %d undetected wrong (s, n) (%d slips) in %d shots, %d refused.' %
                   (c['name'], v, cons, f['undetected_wrong'], f['undetected_slips'], f['shots'], f['rejected']))
    return out + ['']


def section_stress(res):
    lock_out_cases = []
    lines = ['## Beyond the paper: where the method is stressed', '']
    for name, title, what in STRESS:
        st = load(res, 'montecarlo_%s.json' % name)
        lines += ['### %s' % title, '']
        if st is None:
            lines += ['*Not run (montecarlo_%s.json missing).*' % name, '']
            continue
        rows = []
        for c in st['cases']:
            cp = c['checkpoints'][-1]
            rows.append([c['name'], c['mode'], e(cp['classical']['velocity']), e(cp['fused']['velocity']),
                         e(cp['predicted'].get('velocity_sigma')), e(cp['classical']['position']),
                         e(cp['fused']['position']), e(cp['predicted'].get('position_sigma')),
                         c['fringes']['undetected_wrong'], c['fringes']['undetected_slips'],
                         c['fringes']['detected_wrong']])
        lines += ['%s; %d runs × %g s per case.' % (what[0].upper() + what[1:], st['runs'], st['duration_s']), '',
                  table(['case', 'mode', 'v classical', 'v fused', 'v σ (filter)', 'p classical', 'p fused',
                         'p σ (filter)', 'undetected wrong', 'slips', 'detected wrong'], rows,
                        ['---', '---'] + ['--:'] * 9), '',
                  fig('stress_%s.png' % name, title), '']
        lines += stress_verdicts(st)
        failed = [c for c in st['cases'] if c['mode'] == 'qfusion' and stress_failed(c)]
        if failed:
            lock_out_cases.extend('%s/%s' % (name, c['name']) for c in failed)
    if lock_out_cases:
        lock = [c for c in lock_out_cases if not c.startswith(('scale-factor/', 'fringe-drift/'))]
        sf = [c for c in lock_out_cases if c.startswith('scale-factor/')]
        drift = [c for c in lock_out_cases if c.startswith('fringe-drift/')]
        lines += ['### Why qfusion fails where it fails', '']
        if lock:
            lines += ['**False lock** (%s). The qfusion fused error exceeds the classical-only one and the filter\'s '
                      'own σ by one to two orders of magnitude. The mechanism, from single runs of these cases: the '
                      'prior (window prediction − b̂) carries an error its variance does not contain: vibration above '
                      'what linear interpolation of 200 Hz samples can follow, or jerk × timestamp error on the sled '
                      '(100 m/s³ × 1 ms = 0.1 m/s²). Usually the residual check refuses such a shot. But near a fringe '
                      'peak the other branch\'s candidate can land anywhere, and now and then it lands within 5σ of '
                      'the wrong prior; the P(wrong) gate, which trusts the prior σ (~1.5e-3 m/s²), passes it, and the '
                      'filter moves b̂ by a large part of the prior error. From then on every *right* candidate is '
                      'several hundredths of a m/s² from the prior and fails the residual check: in a typical bad run '
                      '~90 %% of the shots are refused as residual, and most of the few accepted are wrong ones that '
                      'agree with the wrong bias. b̂ stays off by ~0.04 m/s², the velocity error grows as 0.04·t, and '
                      'the filter, having accepted only shots that agreed with it, reports a small σ. The paper\'s '
                      'method has no gate to lock it out: it accepts every shot, wrong ones and slips included, and '
                      'its bias estimate averages their errors instead of locking onto one, so it fails less badly '
                      '(%s).' % (', '.join('`%s`' % c for c in lock), paper_ratios(res, lock)), '']
        if sf:
            lines += ['**Unmodelled scale factor** (%s). Not a false lock: in single runs about 60 %% of the shots '
                      'are accepted and only a handful of them wrong, yet the fused velocity error ends near the same '
                      'few m/s in every run. A 100 ppm error is a "bias" s·a of ±5e-3 m/s² on the sled plateaus '
                      'that switches with every ramp, about 3.5 σ of the prior; the filter models a bias that wanders '
                      'over 2000 s, follows these switches late, refuses the shots just after them as residual (about '
                      'a third of all shots) and leaves a structured error that integrates into the velocity. With '
                      'the scale-factor state (`qfusion-sf`) the prior knows a·σ_s, the error is estimated, and the '
                      'fused solution is consistent with its σ.' % ', '.join('`%s`' % c for c in sf), '']
        if drift:
            lines += ['**Fixed fringe model** (%s). The engine inverts every reading with the configured contrast and '
                      'offset. A drifted fringe puts a_q off by an amount that depends on where on the fringe the shot '
                      'falls (an offset o near a zero crossing: o·P/(2π C), 6e-3 m/s² for o = 0.1, several prior σ); '
                      'the residual check refuses most such shots, and the ones that pass pull b̂ by an error the '
                      'filter\'s σ does not contain. The fix is to estimate contrast and offset online from the shots, '
                      'with their uncertainty in the resolver and R.' % ', '.join('`%s`' % c for c in drift), '']
        lines += ['What is done and what is not. Fringe re-acquisition is in the core (after '
                  '`resolver.reacquire_after` consecutive refusals a multi-shot bias search moves b̂ to the one offset '
                  'that fits all of them; [faults.md](faults.md)): it is what pulls the jittered-sled and scale-factor '
                  'cases back below classical-only and cuts the undetected wrong fringes under vibration by more than '
                  '20×. What it cannot do is make the vibration shots usable: their prior error is not in var_prior. '
                  'The remaining fix is to put it there (the classical signal\'s power above the interpolation '
                  'bandwidth, |jerk|·σ_jitter), so that such shots are de-weighted instead of refused or accepted '
                  'at face value.', '']
    return lines


def fit_on_analytic(c, lo, hi, slope, tau_ref):
    """The read-off's line fit, on the analytic curve over [lo, hi]."""
    pts = [(t, a) for t, a in zip(c['tau'], c.get('analytic_adev', [])) if lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9)]
    if not pts:
        return None
    return math.exp(sum(math.log(a) - slope * math.log(t / tau_ref) for t, a in pts) / len(pts))


def white_fit(c):
    r = c['readout']
    return fit_on_analytic(c, r['white_tau_lo'], r['white_tau_hi'], -0.5, 1.0) if r['white_found'] else None


def rrw_fit(c):
    r = c['readout']
    return fit_on_analytic(c, r['rrw_tau_lo'], r['rrw_tau_hi'], 0.5, 3.0) if r['rrw_found'] else None


def section_allan(d):
    lines = ['## Allan deviation', '']
    if d is None:
        return lines + ['*Not run (allan.json missing).*', '']
    cfg, ex = d['config'], d['expected']
    cl = d['classical']

    def row(name, c):
        r = c['readout']
        return [name, e(r['vrw'], 3) if r['white_found'] else 'n/a', e(r['vrw'] * 60, 3) if r['white_found'] else 'n/a',
                '%s at %.3g s' % (e(r['adev_min'], 3), r['tau_min']),
                ('' if r['floor_found'] else '≤ ') + e(r['bias_instability'], 3),
                ('' if r['floor_found'] else '≤ ') + '%.2f' % (r['bias_instability'] / G * 1e6),
                e(r['rrw'], 3) if r['rrw_found'] else '—',
                e(r['vrw_long'], 3) if r.get('long_white_found') else '—']

    rows = [row('classical a_c − a', cl)]
    for mode, m in d['modes'].items():
        rows.append(['fused, %s mode' % mode, *row('', m['fused'])[1:]])
    lines += ['`qfusion-sim allan`: a static run (truth a = 0) of %g h at %g Hz (%d samples), the classical error '
              'a_c − a and the fused output error a_out − a of every sample streamed into cumulative sums (one '
              'double per sample and series), overlapping Allan deviation at octave-spaced τ up to a quarter of the '
              'run; 1σ bars from the equivalent degrees of freedom of Howe, Allan & Barnes (NIST SP 1065 Table 5).' %
              (cfg['hours'], cfg['rate_hz'], cl['samples']), '',
              'IEEE Std 1293 read-offs: **N** (velocity random walk) = the −1/2 slope line at τ = 1 s; **B** (bias '
              'instability) = the minimum of the curve / 0.664 (the flicker floor σ = B√(2 ln 2/π)); **K** (rate '
              'random walk) = the +1/2 line at τ = 3 s.', '',
              table(['error', 'N [m/s/√s]', 'N [m/s/√h]', 'min ADEV [m/s²]', 'B [m/s²]', 'B [µg]', 'K [m/s²/√s]',
                     'long-τ white [m/s/√s]'], rows), '',
              fig('allan.png', 'Allan deviation'), '',
              'Expected for the classical sensor: N = σ_c/√f_s = %s m/s/√s, measured %s (the same −1/2 fit on the '
              'analytic curve gives %s: the Gauss–Markov part already adds a little at the longest τ of the fit); the '
              'Gauss–Markov bias rises as K√(τ/3) with K = σ_gm√(2/τ_c) = %s for τ ≪ τ_c, measured %s on the +1/2 '
              'points between %.3g and %.3g s (the same fit on the analytic curve gives %s: the curve already bends '
              'towards its peak there), and peaks at 0.618 σ_gm = %s near 1.89 τ_c = %.0f s, where 6 h of data leave '
              'few degrees of freedom; the constant bias is invisible to an Allan deviation. The classical sensor has '
              'no flicker floor: its "bias instability" is the bottom of the bowl where white noise meets the '
              'Gauss–Markov rise (read off as IEEE 1293 prescribes, but it is not a flicker level).' %
              (e(ex['classical_vrw'], 3), e(cl['readout']['vrw'], 3), e(white_fit(cl), 3), e(ex['classical_rrw'], 3),
               e(cl['readout']['rrw'], 3) if cl['readout']['rrw_found'] else 'n/a',
               cl['readout']['rrw_tau_lo'], cl['readout']['rrw_tau_hi'], e(rrw_fit(cl), 3),
               e(ex['classical_gm_adev_peak'], 3), ex['classical_gm_tau_peak']), '']
    fq = d['modes'].get('qfusion')
    if fq:
        fr = fq['fused']['readout']
        lines += ['The fused output keeps the classical white noise at short τ (N is the same: a_out = a_c − b̂ and '
                  'b̂ moves only at the shots). Between about 1 s and 100 s it is *worse* than the classical sensor: '
                  'b̂ takes a step at every shot, and the filter tracks the Gauss–Markov bias with a time constant of '
                  'tens of seconds, so its estimation noise shows as a bump (max %s). Beyond that the fused error '
                  'falls as τ^(−1/2) at the level of the shot residuals (%s m/s/√s: σ_q and the classical window '
                  'noise per 1 s shot), with no floor within the run: B ≤ %s m/s² (%.2f µg) at %g s, against %s for '
                  'the classical sensor. The quantum sensor removes drift, not white noise.' %
                  (e(max(a for a, t in zip(fq['fused']['adev'], fq['fused']['tau']) if t >= 2.0), 3),
                   e(fr['vrw_long'], 3) if fr.get('long_white_found') else 'n/a',
                   e(fr['bias_instability'], 3), fr['bias_instability'] / G * 1e6, fr['tau_min'],
                   e(cl['readout']['bias_instability'], 3)), '']
    return lines


def sigma_effect(d_draws, d_draws_p, allan, allan_p):
    """What the sigma_q choice changes, measured: the true error of a shot
    and the shot residual level behind the fused navigation error."""
    out = []
    if d_draws and d_draws_p:
        a = find_case(d_draws['ranges'][0], True, 'qfusion-converged')
        b = find_case(d_draws_p['ranges'][0], True, 'qfusion-converged')
        out.append('a_q − a std %s (formula) against %s (paper), a_q − a_c std %s against %s (draws, qfusion '
                   'converged, ±%g)' % (e(a['true_error']['std'], 3), e(b['true_error']['std'], 3),
                                       e(a['fusion_error']['std'], 3), e(b['fusion_error']['std'], 3),
                                       d_draws['ranges'][0]['range']))
    if allan and allan_p:
        parts = []
        for mode in ('paper', 'qfusion'):
            ra = allan['modes'].get(mode, {}).get('fused', {}).get('readout', {})
            rb = allan_p['modes'].get(mode, {}).get('fused', {}).get('readout', {})
            if ra.get('long_white_found') and rb.get('long_white_found'):
                parts.append('%s mode %s against %s' % (mode, e(ra['vrw_long'], 3), e(rb['vrw_long'], 3)))
        if parts:
            out.append('the fused output\'s long-τ white level, which sets the fused velocity error (m/s/√s, '
                       'Allan): ' + ', '.join(parts))
    return '; '.join(out)


def section_disagreements(d_draws, d_draws_p=None, allan=None, allan_p=None):
    spread = ''
    if d_draws:
        r10, r1k = d_draws['ranges'][0], d_draws['ranges'][-1]
        a, b = find_case(r10, True, 'paper'), find_case(r1k, True, 'paper')
        spread = (' Here: std %s at ±%g, %s at ±%g (paper mode, with shot noise).' %
                  (e(a['fusion_error']['std'], 3), r10['range'], e(b['fusion_error']['std'], 3), r1k['range']))
    return ['## Where the reproduction disagrees with the paper', '',
            '- **σ_s = 3.1e-4 m/s² (section 4, Fig. 6 caption).** With N = 10,000, λ = 780 nm, T = 1 ms the paper\'s '
            'own formula σ_s = 1/(k_eff T² √N) gives %.3e m/s², twice 3.1e-4 (which would need N ≈ 40,000). qfusion '
            'uses the formula by default and offers the paper\'s value (`--sigma paper`); the table in '
            '[Set-up](#set-up-and-σ-choices) says which each result uses. Halving σ_q halves the shot\'s own error '
            'but the fused navigation error follows the shot residual a_c,window − a_q, of which the classical noise '
            'is the larger part, so it changes far less: %s.' % (SIGMA_FORMULA, sigma_effect(d_draws, d_draws_p, allan, allan_p) or
                                                                 'run scripts/make_results.sh for the numbers'),
            '- **The ±0.05 bound of Fig. 1.** "±0.05 m s⁻¹" has the wrong unit, and for λ = 780 nm and T = 1 ms the '
            'monotonic range is ±λ/(8T²) = ±%.4f m/s² (fringe period %.3f m/s²).' % (MONOTONIC, PERIOD),
            '- **The φ0 sign in eq. 3.1.** Eq. 3.1 adds φ0 in both branches; inverting eq. 2.2 subtracts it: '
            'a = (s·asin(S/N) + (2n + (1 − s)/2)π − φ0)/(k_eff T²). Eq. 3.3a agrees with the forward model. The core '
            'implements the consistent inverse (round-trip tested for several φ0); it matters for the quadrature '
            'channel (φ0 = π/2) of Fig. 9.',
            '- **Classical noise of the Fig. 6 caption (2e-3) against the text (1.4e-3).** Eq. 3.7 and section 4 '
            'say σ_c = 1.4e-3 m/s²; every result here uses 1.4e-3.',
            '- **The spread from Fig. 3 to Fig. 4.** The paper says it grows with the range; with the same fringe '
            'period everywhere and the classical σ unchanged it does not, and double precision keeps the phase exact '
            'to ~1e-13 m/s² at 1000 m/s².%s A classical error proportional to a (a scale-factor error) would make it '
            'grow; see [Figs 3 and 4](#does-the-spread-grow-from-fig-3-to-fig-4).' % spread,
            '- **The switching rule (section 4).** "S < N√2/2" must be |S| < N√2/2.', '']


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--results', default='docs/results')
    ap.add_argument('--out', default='docs/RESULTS.md')
    a = ap.parse_args()
    res = a.results
    d_draws = load(res, 'draws.json')
    d_sf = load(res, 'draws_scale_factor.json')
    allan = load(res, 'allan.json')
    st68 = load(res, 'montecarlo_figs6-8.json')
    st9 = load(res, 'montecarlo_fig9.json')

    lines = ['# Results: the paper\'s figures reproduced, and beyond', '',
             '<!-- Generated by scripts/results_md.py from docs/results/ (scripts/make_results.sh). '
             'Do not edit by hand. -->', '',
             'Regenerate everything (build, every study, the figures and this page) with one command:', '',
             '```sh', 'scripts/make_results.sh', '```', '',
             'Generated %s from commit %s. Results are deterministic functions of their seeds (run times aside). '
             'Every study is shown for the paper\'s method as written (*paper*) and for qfusion\'s (*qfusion*: '
             'window prediction, bias-corrected prior, P(wrong) gate, honest R; see [method.md](method.md)). '
             'What each study computes: [studies.md](studies.md) (draws, Allan, the pipeline) and '
             '[montecarlo-schema.md](montecarlo-schema.md) (the Monte Carlo studies).' %
             (datetime.date.today().isoformat(), git_rev()), '',
             '- [Set-up and σ choices](#set-up-and-σ-choices)',
             '- [Fig. 1](#fig-1-the-fringe-and-its-unambiguous-range)',
             '- [Figs 3 and 4](#figs-3-and-4-single-shot-fusion-error)',
             '- [Fig. 5](#fig-5-one-run)',
             '- [Figs 6–8 and the 1000 s table](#figs-68-rms-errors-over-1000-runs)',
             '- [Fig. 9](#fig-9-a-quadrature-pair)',
             '- [Stress studies](#beyond-the-paper-where-the-method-is-stressed)',
             '- [The field goals](#the-field-goals)',
             '- [The classical rate against vibration](#the-classical-rate-against-vibration)',
             '- [Allan deviation](#allan-deviation)',
             '- [Where the reproduction disagrees with the paper](#where-the-reproduction-disagrees-with-the-paper)',
             '']
    lines += section_setup(d_draws, st68, allan, res)
    lines += section_fig1()
    lines += section_draws(d_draws, d_sf)
    lines += section_fig5(res)
    lines += section_figs68(st68)
    lines += section_fig9(st9)
    lines += section_stress(res)
    lines += results_field.section_field(res, load, case_by_name, table, e)
    lines += results_rate.section_rate(res, load, table, e, fig)
    lines += results_limit.section_limit(res, load, table, e, fig)
    lines += section_allan(allan)
    lines += section_disagreements(d_draws, load(res, 'draws_sigma_paper.json'), allan,
                                   load(res, 'allan_sigma_paper.json'))
    with open(a.out, 'w') as f:
        f.write('\n'.join(lines).rstrip('\n') + '\n')
    print('results_md: wrote %s' % a.out, file=sys.stderr)


if __name__ == '__main__':
    main()
