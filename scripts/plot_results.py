#!/usr/bin/python3
"""Renders the qfusion study results as PNG figures shaped like the paper's.

  scripts/plot_results.py [--results docs/results] [--out docs/results/figures] [--only NAME ...]

Inputs (in --results; a figure whose input is missing is skipped, with a note):
  draws.json                    qfusion-sim draws          Figs 3/4
  fig5_series.csv, fig5_zoom.csv, fig5_shots.csv            Fig 5 (scripts/fig5_series.py)
  montecarlo_figs6-8.json       qfusion-sim montecarlo     Figs 6-8
  montecarlo_fig9.json                                     Fig 9
  montecarlo_{vibration,sled,scale-factor,jitter,fringe-drift}.json  stress studies
  allan.json                    qfusion-sim allan          Allan deviation
The Monte Carlo files follow docs/montecarlo-schema.md (version 1).

Debian's python3 with python3-numpy and python3-matplotlib (Agg backend).
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import LogLocator  # noqa: E402

import results_limit  # noqa: E402
import results_rate  # noqa: E402

# The paper's atom interferometer.
WAVELENGTH = 780e-9
T_HALF = 1e-3
K_EFF = 4.0 * np.pi / WAVELENGTH
SCALE = K_EFF * T_HALF ** 2           # rad per m/s^2
PERIOD = 2.0 * np.pi / SCALE           # 0.39 m/s^2
MONOTONIC = 0.5 * np.pi / SCALE        # 0.0975 m/s^2

C_TRUTH = 'black'
C_CLASSICAL = 'tab:blue'
C_PAPER = 'tab:orange'
C_QFUSION = 'tab:red'
C_QUANTUM = 'tab:green'
C_NOISE = 'tab:blue'      # Figs 3/4: with shot noise (the paper's blue)
C_NONOISE = 'tab:orange'  # without (the paper's orange)

plt.rcParams.update({
    'figure.dpi': 110,
    'savefig.dpi': 110,
    'font.size': 9,
    'axes.titlesize': 10,
    'axes.grid': True,
    'grid.alpha': 0.3,
    'legend.fontsize': 8,
    'legend.framealpha': 0.85,
})


def note(msg):
    print('plot_results: ' + msg, file=sys.stderr)


def load_json(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def save(fig, out, name):
    path = os.path.join(out, name)
    fig.savefig(path, bbox_inches='tight')
    plt.close(fig)
    note('wrote ' + path)
    return path


def fmt_sci(x):
    if x is None:
        return 'n/a'
    if x == 0:
        return '0'
    return '%.2e' % x


# --------------------------------------------------------------------- Fig 1


def fig1(out):
    a = np.linspace(-1.0, 1.0, 4001)
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    ax.plot(a, np.sin(SCALE * a), color='tab:blue', lw=1.2, label='S/N = sin(k_eff a T²), λ = 780 nm, T = 1 ms')
    ax.axvspan(-MONOTONIC, MONOTONIC, color='tab:green', alpha=0.15,
               label='monotonic range ±λ/(8T²) = ±%.4f m/s²' % MONOTONIC)
    for x in (-0.05, 0.05):
        ax.axvline(x, color='tab:red', ls='--', lw=1.0, label='paper\'s "±0.05" bound' if x > 0 else None)
    s0 = 0.6
    ax.axhline(s0, color='black', ls='--', lw=0.8)
    # The preimages of S/N = 0.6 (the paper's circles and boxes).
    th = np.arcsin(s0)
    n = np.arange(-3, 4)
    for branch, mk, col in ((1, 'o', 'tab:blue'), (-1, 's', 'darkgreen')):
        base = th if branch > 0 else np.pi - th
        xs = (base + 2 * np.pi * n) / SCALE
        xs = xs[np.abs(xs) <= 1.0]
        ax.plot(xs, np.full_like(xs, s0), mk, mfc='none', color=col, ms=6,
                label='preimages, s = %+d' % branch)
    ax.set_xlabel('a [m/s²]')
    ax.set_ylabel('S/N')
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1.15, 1.35)
    ax.set_title('Fig 1 reproduced: the fringe is %.3f m/s² wide; S/N is one-to-one only within ±%.4f m/s²'
                 % (PERIOD, MONOTONIC))
    ax.legend(loc='upper center', ncol=3, fontsize=7)
    return save(fig, out, 'fig1_fringe.png')


# ------------------------------------------------------------------ Figs 3/4

PRIOR_TITLE = {
    'paper': 'paper (raw a_c, nearest candidate)',
    'qfusion-fresh': 'qfusion, fresh-start prior',
    'qfusion-converged': 'qfusion, converged filter',
}


def hist_step(ax, h, color, label, log=False):
    edges = np.asarray(h['edges'])
    counts = np.asarray(h['counts'], dtype=float)
    ax.stairs(counts, edges, color=color, fill=True, alpha=0.35)
    ax.stairs(counts, edges, color=color, lw=1.0, label=label)
    if log:
        ax.set_yscale('log')
        ax.set_ylim(0.5, None)


def find_case(rng, noise, prior):
    for c in rng['cases']:
        if c['shot_noise'] == noise and c['prior'] == prior:
            return c
    return None


def fig_draws(d, rng, out, name, fignum):
    cfg = d['config']
    priors = ['paper', 'qfusion-fresh', 'qfusion-converged']
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.6))
    for j, prior in enumerate(priors):
        for i, (key, xlabel) in enumerate((('fusion_error', 'fusion error a_q − a_c [m/s²]'),
                                           ('true_error', 'true error a_q − a [m/s²]'))):
            ax = axes[i, j]
            for noise, color, lab in ((True, C_NOISE, 'with shot noise'), (False, C_NONOISE, 'without')):
                c = find_case(rng, noise, prior)
                if c is None:
                    continue
                s = c[key]
                label = '%s: mean %s, std %s' % (lab, fmt_sci(s['mean']), fmt_sci(s['std']))
                hist_step(ax, s['hist'], color, label, log=(key == 'true_error'))
            c = find_case(rng, True, prior)
            if i == 0:
                rej = c['draws'] - c['accepted']
                ax.set_title('%s\naccepted %d / %d%s, wrong (s,n) %d, slips %d' %
                             (PRIOR_TITLE[prior], c['accepted'], c['draws'],
                              ' (%d refused)' % rej if rej else '', c['wrong'], c['slips']), fontsize=9)
            lo, hi = ax.get_ylim()
            ax.set_ylim(lo, hi * (30.0 if key == 'true_error' else 1.45))
            ax.set_xlabel(xlabel)
            ax.set_ylabel('draws per bin' + (' (log)' if key == 'true_error' else ''))
            ax.legend(loc='upper right', fontsize=6.5)
            ax.ticklabel_format(axis='x', style='sci', scilimits=(-2, 2))
    sq = cfg['sigma_q']
    fig.suptitle('Fig %d reproduced: %d draws of a ~ U(±%g m/s²); classical a_c = a + b + w (σ_w %.1e, b %.0e + GM %.0e); '
                 'shot noise σ_q = %.2e m/s² (%s)' %
                 (fignum, cfg['draws'], rng['range'], cfg['classical_white_sigma'], cfg['classical_const_bias'],
                  cfg['classical_gm_sigma'], sq, 'formula' if cfg['sigma_choice'] == 'formula' else "paper's 3.1e-4"),
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return save(fig, out, name)


def fig_draws_spread(d, out):
    """Fig 3 against Fig 4 on one axis: does the spread grow?"""
    ranges = d['ranges']
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    styles = ['-', '--', ':']
    for ax, prior in zip(axes, ['paper', 'qfusion-converged']):
        for k, rng in enumerate(ranges):
            c = find_case(rng, True, prior)
            if c is None:
                continue
            s = c['fusion_error']
            h = s['hist']
            ax.stairs(np.asarray(h['counts'], float), np.asarray(h['edges']), ls=styles[k % 3], lw=1.3,
                      label='U(±%g): std %.3e, p1 %.2e, p99 %.2e' % (rng['range'], s['std'], s['p01'], s['p99']))
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi * 1.3)
        ax.set_title('%s, with shot noise' % PRIOR_TITLE[prior])
        ax.set_xlabel('fusion error a_q − a_c [m/s²]')
        ax.set_ylabel('draws per bin')
        ax.legend(loc='upper right', fontsize=7)
        ax.ticklabel_format(axis='x', style='sci', scilimits=(-2, 2))
    fig.suptitle('Figs 3 and 4 on the same bins (the draws are paired: same classical and atom noise): '
                 'the spread does not grow with the range', fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return save(fig, out, 'fig3_4_spread.png')


def figs_draws(res, out):
    d = load_json(os.path.join(res, 'draws.json'))
    if d is None:
        note('draws.json missing: Figs 3/4 skipped')
        return []
    made = []
    for k, rng in enumerate(d['ranges']):
        fignum = 3 if k == 0 else 4
        made.append(fig_draws(d, rng, out, 'fig%d_draws_%g.png' % (fignum, rng['range']), fignum))
    if len(d['ranges']) > 1:
        made.append(fig_draws_spread(d, out))
    return made


# --------------------------------------------------------------------- Fig 5


def read_csv(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        header = f.readline().strip().split(',')
    data = np.genfromtxt(path, delimiter=',', skip_header=1, dtype=None, encoding='utf-8')
    if data.dtype.names is None:
        return {name: data[:, i] for i, name in enumerate(header)}
    return {name: data[n] for name, n in zip(header, data.dtype.names)}


def fig5(res, out):
    s = read_csv(os.path.join(res, 'fig5_series.csv'))
    z = read_csv(os.path.join(res, 'fig5_zoom.csv'))
    q = read_csv(os.path.join(res, 'fig5_shots.csv'))
    if s is None or z is None or q is None:
        note('fig5_*.csv missing: Fig 5 skipped')
        return []
    fig = plt.figure(figsize=(12, 7.6))
    gs = fig.add_gridspec(3, 2, height_ratios=[2.3, 1.3, 1.2], hspace=0.45, wspace=0.18)
    ax = fig.add_subplot(gs[0, :])
    t = s['t']
    ax.plot(t, s['truth_a'], color=C_TRUTH, lw=1.4, label='ground truth a')
    ax.plot(t, s['classical_a'], color=C_CLASSICAL, lw=0.8, label='classical a_c')
    ax.plot(t, s['fused_paper_a'], color=C_PAPER, lw=0.8, ls='--', label='fused, paper mode')
    ax.plot(t, s['fused_qfusion_a'], color=C_QFUSION, lw=0.8, ls=':', label='fused, qfusion mode')
    ax.plot(q['t'], q['a_wrapped'], '.', color=C_QUANTUM, ms=2.5,
            label='quantum alone (wrapped to ±P/2 = ±%.3f)' % (PERIOD / 2))
    ax.set_xlim(0, max(t))
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.25 * (hi - lo))
    ax.set_xlabel('t [s]')
    ax.set_ylabel('specific force [m/s²]')
    ax.set_title('Fig 5 reproduced: one 1000 s run (5 Hz decimated; truth, classical and both fused outputs overlap)')
    ax.legend(loc='upper right', ncol=3, fontsize=7)
    zt0, zt1 = float(z['t'][0]), float(z['t'][-1])
    ax.axvspan(zt0, zt1, color='tab:purple', alpha=0.25)
    qz0, qz1 = 200.0, 230.0
    ax.axvspan(qz0, qz1, color=C_QUANTUM, alpha=0.15)

    # Zoom 1: full rate, a few seconds, minus the truth (on the main panel's
    # scale the four curves are one line: they differ by ~1e-3 m/s^2).
    a1 = fig.add_subplot(gs[1, 0])
    a1.axhline(0, color=C_TRUTH, lw=1.6, label='truth')
    a1.plot(z['t'], z['classical_a'] - z['truth_a'], color=C_CLASSICAL, lw=0.7, label='classical')
    a1.plot(z['t'], z['fused_paper_a'] - z['truth_a'], color=C_PAPER, lw=0.7, ls='--', label='fused paper')
    a1.plot(z['t'], z['fused_qfusion_a'] - z['truth_a'], color=C_QFUSION, lw=0.7, ls=':', label='fused qfusion')
    a1.set_title('zoom (purple): %g–%g s at 200 Hz, minus the truth' % (zt0, zt1), fontsize=9)
    a1.set_xlabel('t [s]')
    a1.set_ylabel('value − truth [m/s²]')
    a1.legend(fontsize=6.5, ncol=4, loc='upper center')
    a1.set_xlim(zt0, zt1)
    lo, hi = a1.get_ylim()
    a1.set_ylim(lo, hi + 0.35 * (hi - lo))
    a1.ticklabel_format(axis='y', style='sci', scilimits=(-2, 2))

    # Zoom 2: the quantum shots in a 30 s window: wrapped vs unwrapped.
    a2 = fig.add_subplot(gs[1, 1])
    m = (t >= qz0) & (t <= qz1)
    a2.plot(t[m], s['truth_a'][m], color=C_TRUTH, lw=1.2, label='truth')
    mq = (q['t'] >= qz0) & (q['t'] <= qz1)
    a2.plot(q['t'][mq], q['a_wrapped'][mq], 'o', color=C_QUANTUM, ms=3.5, mfc='none', label='quantum alone (wrapped)')
    a2.plot(q['t'][mq], q['qfusion_a_q'][mq], 'x', color=C_QFUSION, ms=4, label='unwrapped a_q (qfusion)')
    for k in (-1, 1):
        a2.axhline(k * PERIOD / 2, color=C_QUANTUM, lw=0.6, ls='--')
    a2.set_title('zoom (green): %g–%g s, 1 Hz atom shots' % (qz0, qz1), fontsize=9)
    a2.set_xlabel('t [s]')
    a2.legend(fontsize=6.5, loc='best')
    a2.set_xlim(qz0, qz1)

    # Errors against the truth over the run: the 5 Hz samples (faint) and
    # their 10 s running mean (bold), which shows the bias.
    a3 = fig.add_subplot(gs[2, :])
    dt = float(np.median(np.diff(t)))
    w = max(1, int(round(10.0 / dt)))
    kern = np.ones(w) / w
    for key, col, lab in (('classical_a', C_CLASSICAL, 'classical'), ('fused_paper_a', C_PAPER, 'fused paper'),
                          ('fused_qfusion_a', C_QFUSION, 'fused qfusion')):
        e = s[key] - s['truth_a']
        a3.plot(t, e, color=col, lw=0.3, alpha=0.25)
        a3.plot(t[w - 1:], np.convolve(e, kern, mode='valid'), color=col, lw=1.4, label='%s − truth, 10 s mean' % lab)
    a3.axhline(0, color='black', lw=0.6)
    a3.set_xlim(0, max(t))
    a3.set_ylim(-3.5e-3, 5.5e-3)
    a3.set_xlabel('t [s]')
    a3.set_ylabel('error [m/s²]')
    a3.set_title('errors: 5 Hz samples (faint) and 10 s running means: the classical bias (b_const + GM) is removed',
                 fontsize=9)
    a3.legend(fontsize=6.5, ncol=3, loc='upper right')
    a3.ticklabel_format(axis='y', style='sci', scilimits=(-2, 2))
    return [save(fig, out, 'fig5_run.png')]


# ---------------------------------------------------------------- Figs 6-8

QTY = {
    'accel': ('specific-force error', 'm/s²', 'accel_sigma', 6),
    'velocity': ('velocity error', 'm/s', 'velocity_sigma', 7),
    'position': ('position error', 'm', 'position_sigma', 8),
}


def case_by_name(study, name):
    for c in study['cases']:
        if c['name'] == name:
            return c
    return None


def fig_rms(study, qty, out):
    title, unit, pred_key, num = QTY[qty]
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    cases = [c for c in (case_by_name(study, 'paper'), case_by_name(study, 'qfusion')) if c]
    if not cases:
        plt.close(fig)
        return None
    t = np.asarray(cases[0]['t_s'])
    # Specific force: the bin RMS (over runs and the bin's samples) is the
    # readable one; velocity and position: the value at the bin end.
    src = 'rms_bin' if qty == 'accel' else 'rms'
    ax.plot(t, cases[-1][src]['classical'][qty], color=C_CLASSICAL, lw=1.5, label='classical only (Monte Carlo)')
    for c, col in zip(cases, (C_PAPER, C_QFUSION)):
        ax.plot(t, c[src]['fused'][qty], color=col, lw=1.5, label='fused, %s mode (Monte Carlo)' % c['mode'])
        pred = c['predicted'].get(pred_key)
        if pred is not None:
            ax.plot(t, pred, color=col, lw=1.1, ls='--', label='fused, %s mode: filter\'s own σ' % c['mode'])
    ax.set_yscale('log')
    ax.set_xlim(0, t[-1])
    ax.set_xlabel('t [s]')
    ax.set_ylabel('RMS %s [%s]' % (title, unit))
    label = {'accel': 'specific forces', 'velocity': 'velocity errors', 'position': 'position errors'}[qty]
    ax.set_title('Fig %d reproduced: RMS %s over %d runs (%s)' %
                 (num, label, study['runs'], 'bin RMS' if qty == 'accel' else 'at each time'))
    ax.legend(loc='best', fontsize=7)
    ax.yaxis.set_major_locator(LogLocator(base=10))
    return save(fig, out, 'fig%d_%s.png' % (num, qty))


def figs_678(res, out):
    st = load_json(os.path.join(res, 'montecarlo_figs6-8.json'))
    if st is None:
        note('montecarlo_figs6-8.json missing: Figs 6-8 skipped')
        return []
    return [p for p in (fig_rms(st, q, out) for q in ('accel', 'velocity', 'position')) if p]


# --------------------------------------------------------------------- Fig 9


def fig9_signals(out):
    a = np.linspace(-0.4, 0.4, 2001)
    fig, ax = plt.subplots(figsize=(7.5, 3.2))
    s1 = np.sin(SCALE * a)
    s2 = np.sin(SCALE * a + np.pi / 2)
    ax.plot(a, s1, color='tab:red', lw=0.8, label='φ1 = 0')
    ax.plot(a, s2, color='tab:blue', lw=0.8, label='φ2 = π/2')
    thr = np.sqrt(2) / 2
    ax.plot(np.where(np.abs(s1) < thr, a, np.nan), np.where(np.abs(s1) < thr, s1, np.nan), color='tab:red', lw=3)
    ax.plot(np.where(np.abs(s2) < thr, a, np.nan), np.where(np.abs(s2) < thr, s2, np.nan), color='tab:blue', lw=3)
    for k in (-1, 1):
        ax.axhline(k * thr, color='gray', lw=0.6, ls='--')
    ax.set_xlabel('a [m/s²]')
    ax.set_ylabel('S/N')
    ax.set_title('Fig 9 reproduced: a quadrature pair; bold: the linear parts, |S| < N√2/2 (the switching rule)')
    ax.legend(loc='upper right')
    return save(fig, out, 'fig9_signals.png')


def fig9_compare(res, out):
    st = load_json(os.path.join(res, 'montecarlo_fig9.json'))
    if st is None:
        note('montecarlo_fig9.json missing: Fig 9 comparison skipped')
        return []
    noises = ['accel', 'projection', 'detection']
    combos = ['single', 'switch', 'weighted']
    modes = ['paper', 'qfusion']
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    width = 0.13
    colors = {('paper', 'single'): '#fdd0a2', ('paper', 'switch'): '#fd8d3c', ('paper', 'weighted'): '#a63603',
              ('qfusion', 'single'): '#fcbba1', ('qfusion', 'switch'): '#ef3b2c', ('qfusion', 'weighted'): '#67000d'}
    panels = (('velocity', 'RMS velocity error at 1000 s [m/s]'),
              ('position', 'RMS position error at 1000 s [m]'),
              ('a_q', 'RMS a_q − a_eff, right fringes [m/s²]'))
    for ax, (key, ylabel) in zip(axes, panels):
        k = 0
        for mi, mode in enumerate(modes):
            for ci, comb in enumerate(combos):
                vals = []
                for nz in noises:
                    c = case_by_name(st, '%s-%s-%s' % (nz, mode, comb))
                    if c is None:
                        vals.append(np.nan)
                    elif key == 'a_q':
                        vals.append(c['fringes'].get('rms_a_error_right') or np.nan)
                    else:
                        cp = c['checkpoints'][-1]
                        vals.append(cp['fused'][key])
                x = np.arange(len(noises)) + (k - 2.5) * width
                ax.bar(x, vals, width, color=colors[(mode, comb)], label='%s, %s' % (mode, comb))
                k += 1
        ax.set_xticks(np.arange(len(noises)))
        ax.set_xticklabels(['%s noise' % n for n in noises])
        ax.set_ylabel(ylabel)
        lo, hi = ax.get_ylim()
        ax.set_ylim(0, hi * 1.3)
        ax.ticklabel_format(axis='y', style='sci', scilimits=(-2, 2))
        if key != 'a_q':
            cl = [case_by_name(st, '%s-qfusion-single' % nz) for nz in noises]
            clv = [c['checkpoints'][-1]['classical'][key] for c in cl if c]
            if clv:
                ax.set_title('classical only: %.3g %s (off scale)' % (np.mean(clv), 'm/s' if key == 'velocity' else 'm'),
                             fontsize=8)
        else:
            ax.set_title('the paper claims the pair halves the Fig 3 spread', fontsize=8)
    axes[0].legend(fontsize=6.5, ncol=3, loc='upper left')
    fig.suptitle('Fig 9 study: one interferometer, the paper\'s switching rule and variance-weighted fusion of a quadrature '
                 'pair (%d runs × %g s)' % (st['runs'], st['duration_s']), fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return [save(fig, out, 'fig9_compare.png')]


# ---------------------------------------------------------------- stress


STRESS = [('vibration', 'platform vibration (5–50 Hz, up to 5 m/s²)'),
          ('sled', 'rocket sled (±50 m/s², jerk 100 m/s³)'),
          ('scale-factor', 'classical scale factor 100 ppm (sled profile)'),
          ('jitter', 'classical timestamp jitter ±1 ms'),
          ('fringe-drift', 'fringe contrast 1 → 0.6, offset 0 → ±0.1 over the run')]


def fig_stress(res, out):
    made = []
    for name, title in STRESS:
        st = load_json(os.path.join(res, 'montecarlo_%s.json' % name))
        if st is None:
            note('montecarlo_%s.json missing: stress figure skipped' % name)
            continue
        cases = st['cases']
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.9))
        x = np.arange(len(cases))
        for ax, key, unit in zip(axes[:2], ('velocity', 'position'), ('m/s', 'm')):
            cl = [c['checkpoints'][-1]['classical'][key] for c in cases]
            fu = [c['checkpoints'][-1]['fused'][key] for c in cases]
            pr = [c['checkpoints'][-1]['predicted'].get(key + '_sigma') for c in cases]
            ax.plot(x, cl, 'o', color=C_CLASSICAL, ms=7, label='classical only')
            for xi, c, f in zip(x, cases, fu):
                ax.plot([xi], [f], 's', color=C_PAPER if c['mode'] == 'paper' else C_QFUSION, ms=7)
            ax.plot([], [], 's', color=C_PAPER, label='fused, paper mode')
            ax.plot([], [], 's', color=C_QFUSION, label='fused, qfusion mode')
            ax.plot(x, [p if p is not None else np.nan for p in pr], '_', color='black', ms=16, mew=2,
                    label="filter's own σ")
            ax.set_yscale('log')
            ax.set_xlim(-0.6, len(cases) - 0.4)
            ax.set_xticks(x)
            ax.set_xticklabels([c['name'] for c in cases], rotation=20, fontsize=7.5)
            ax.set_ylabel('RMS %s error at %g s [%s]' % (key, st['duration_s'], unit))
            ax.grid(True, which='both', axis='y', alpha=0.3)
        axes[0].legend(fontsize=6.5, loc='best')
        ax = axes[2]
        und = [c['fringes']['undetected_wrong'] for c in cases]
        slips = [c['fringes']['undetected_slips'] for c in cases]
        det = [c['fringes']['detected_wrong'] for c in cases]
        rej = [c['fringes']['rejected'] for c in cases]
        ax.bar(x - 0.3, np.maximum(und, 0.5), 0.2, color='tab:red', label='undetected wrong (s,n)')
        ax.bar(x - 0.1, np.maximum(slips, 0.5), 0.2, color='darkred', label='  of which full-cycle slips')
        ax.bar(x + 0.1, np.maximum(det, 0.5), 0.2, color='tab:green', label='detected wrong (refused)')
        ax.bar(x + 0.3, np.maximum(rej, 0.5), 0.2, color='tab:gray', label='refused shots')
        ax.set_yscale('log')
        top = max([1] + und + det + rej)
        ax.set_ylim(0.5, top * 300)
        ax.set_xticks(x)
        ax.set_xticklabels([c['name'] for c in cases], rotation=20, fontsize=7.5)
        ax.set_ylabel('shots (of %d per case; 0 drawn at 0.5)' % cases[0]['fringes']['shots'])
        ax.legend(fontsize=6.5, loc='upper center', ncol=2)
        fig.suptitle('Stress study: %s, %d runs × %g s' % (title, st['runs'], st['duration_s']), fontsize=10)
        fig.tight_layout(rect=(0, 0, 1, 0.92))
        made.append(save(fig, out, 'stress_%s.png' % name))
    return made


# ---------------------------------------------------------------- Allan


def fig_allan(res, out):
    d = load_json(os.path.join(res, 'allan.json'))
    if d is None:
        note('allan.json missing: Allan figure skipped')
        return []
    fig, ax = plt.subplots(figsize=(9.5, 6.2))
    cl = d['classical']

    def curve(c, color, label, marker):
        tau = np.asarray(c['tau'])
        ad = np.asarray(c['adev'])
        lo = np.asarray(c['adev_lo'])
        hi = np.asarray(c['adev_hi'])
        ax.errorbar(tau, ad, yerr=[ad - lo, hi - ad], color=color, marker=marker, ms=3.5, lw=1.3, capsize=2,
                    label=label)

    curve(cl, C_CLASSICAL, 'classical error a_c − a', 'o')
    ax.plot(cl['tau'], cl['analytic_adev'], color=C_CLASSICAL, ls='--', lw=0.9,
            label='classical, analytic (white + Gauss–Markov)')
    for mode, col, mk in (('paper', C_PAPER, 's'), ('qfusion', C_QFUSION, '^')):
        m = d['modes'].get(mode)
        if m:
            curve(m['fused'], col, 'fused error, %s mode' % mode, mk)
    tau = np.asarray(cl['tau'])
    # Slope guides through the read-offs, and the numbers in a box.
    r = cl['readout']
    lines = ['classical (IEEE 1293 read-offs):']
    if r['white_found']:
        tt = tau[tau <= 30]
        ax.plot(tt, r['vrw'] / np.sqrt(tt), color='gray', lw=0.9, ls=':')
        lines.append('  N (VRW, −1/2 line at 1 s) = %.3e m/s/√s = %.3e m/s/√h' % (r['vrw'], r['vrw'] * 60))
    lines.append('  min %.3e m/s² at τ = %.3g s → B = min/0.664 = %.3e m/s² (%.2f µg)%s' %
                 (r['adev_min'], r['tau_min'], r['bias_instability'], r['bias_instability'] / 9.80665e-6,
                  '' if r['floor_found'] else ' (no floor: upper bound)'))
    tt = tau[(tau >= r['tau_min'] / 8) & (tau <= r['tau_min'] * 8)]
    ax.plot(tt, np.full_like(tt, r['adev_min']), color='gray', lw=0.9, ls='-.')
    if r['rrw_found']:
        tt = tau[(tau >= 1) & (tau <= 3000)]
        ax.plot(tt, r['rrw'] * np.sqrt(tt / 3.0), color='gray', lw=0.9, ls=':')
        lines.append('  K (RRW, +1/2 line at 3 s) = %.3e m/s²/√s' % r['rrw'])
    for mode, col in (('paper', C_PAPER), ('qfusion', C_QFUSION)):
        m = d['modes'].get(mode)
        if not m:
            continue
        fr = m['fused']['readout']
        lines.append('fused, %s mode:' % mode)
        lines.append('  N = %.3e m/s/√s; min %.3e at τ = %.3g s → B %s %.3e m/s² (%.2f µg)' %
                     (fr['vrw'], fr['adev_min'], fr['tau_min'], '=' if fr['floor_found'] else '≤',
                      fr['bias_instability'], fr['bias_instability'] / 9.80665e-6))
        if fr.get('long_white_found'):
            tt = tau[tau >= fr['long_white_tau_lo'] / 2]
            ax.plot(tt, fr['vrw_long'] / np.sqrt(tt), color=col, lw=0.9, ls=':')
            lines.append('  long-τ −1/2 line: %.3e m/s²·√s (τ %.3g–%.3g s)' %
                         (fr['vrw_long'], fr['long_white_tau_lo'], fr['long_white_tau_hi']))
    ymin = min(min(c['adev_lo']) for c in [cl] + [m['fused'] for m in d['modes'].values()])
    ymax = max(max(c['adev_hi']) for c in [cl] + [m['fused'] for m in d['modes'].values()])
    ax.set_yscale('log')
    ax.set_ylim(ymin / 12.0, ymax * 1.6)
    ax.text(0.01, 0.01, '\n'.join(lines), transform=ax.transAxes, ha='left', va='bottom', fontsize=6.5,
            family='monospace', bbox=dict(boxstyle='round', fc='white', ec='0.7', alpha=0.9))
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('averaging time τ [s]')
    ax.set_ylabel('overlapping Allan deviation [m/s²]')
    cfg = d['config']
    ax.set_title('Allan deviation, static run of %g h at %g Hz (a = 0); bars: 1σ (edf of Howe, Allan & Barnes)'
                 % (cfg['hours'], cfg['rate_hz']), fontsize=9)
    ax.legend(loc='upper center', bbox_to_anchor=(0.42, 1.0), fontsize=7)
    ax.grid(True, which='both', alpha=0.25)
    return [save(fig, out, 'allan.png')]


# -------------------------------------------------------------------- main

FIGURES = {
    'fig1': lambda res, out: [fig1(out)],
    'draws': figs_draws,
    'fig5': fig5,
    'figs6-8': figs_678,
    'fig9': lambda res, out: [fig9_signals(out)] + fig9_compare(res, out),
    'stress': fig_stress,
    'allan': fig_allan,
    'rate': lambda res, out: results_rate.fig_rate(res, out, load_json, save, plt),
    'limit': lambda res, out: results_limit.fig_limit(res, out, load_json, save, plt),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--results', default='docs/results')
    ap.add_argument('--out', default=None, help='default: RESULTS/figures')
    ap.add_argument('--only', action='append', choices=sorted(FIGURES), help='render only these (repeatable)')
    a = ap.parse_args()
    out = a.out or os.path.join(a.results, 'figures')
    os.makedirs(out, exist_ok=True)
    made = []
    for name in (a.only or list(FIGURES)):
        made += [p for p in FIGURES[name](a.results, out) if p]
    note('%d figures in %s' % (len(made), out))


if __name__ == '__main__':
    main()
