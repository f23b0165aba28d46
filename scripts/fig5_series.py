#!/usr/bin/python3
"""Fig 5 data: one 1000 s run (paper and qfusion mode, same seed, so the same
truth, classical samples and atom shots) reduced to files small enough to
commit:

  fig5_series.csv  every 40th sample (5 Hz): t, truth, classical, fused (both modes)
  fig5_zoom.csv    the same at every sample (200 Hz) inside the zoom window(s)
  fig5_shots.csv   every shot: true a_eff, the resolved a_q of each mode with
                   its decision and verdict, and the wrapped quantum reading

The wrapped reading is what the interferometer alone reports: its phase
without the fringe count, a_wrapped = a_q - P round(a_q / P) with the fringe
period P = lambda / (2 T^2), i.e. within +-P/2 (+-0.195 m/s^2).

usage: fig5_series.py PAPER_CSV QFUSION_CSV OUT_DIR [--every 40] [--zoom T0:T1 ...]
"""
import argparse
import csv
import os
import sys

import numpy as np

WAVELENGTH = 780e-9
T_HALF = 1e-3
PERIOD = WAVELENGTH / (2.0 * T_HALF ** 2)


def load_series(path):
    with open(path) as f:
        header = f.readline().strip().split(',')
    data = np.loadtxt(path, delimiter=',', skiprows=1)
    return {name: data[:, i] for i, name in enumerate(header)}


def load_shots(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('paper_csv')
    ap.add_argument('qfusion_csv')
    ap.add_argument('out_dir')
    ap.add_argument('--every', type=int, default=40)
    ap.add_argument('--zoom', action='append', default=None,
                    help='zoom window T0:T1 [s] (repeatable); default 600:602')
    a = ap.parse_args()
    zooms = a.zoom or ['600:602']
    zooms = [tuple(float(x) for x in z.split(':')) for z in zooms]

    p = load_series(a.paper_csv)
    q = load_series(a.qfusion_csv)
    n = min(len(p['t']), len(q['t']))
    for k in ('t', 'truth_a', 'classical_a'):
        if not np.array_equal(p[k][:n], q[k][:n]):
            sys.exit('fig5_series: the two runs do not share truth and classical samples (seed?)')
    os.makedirs(a.out_dir, exist_ok=True)

    cols = ['t', 'truth_a', 'classical_a', 'fused_paper_a', 'fused_qfusion_a']
    table = np.column_stack([p['t'][:n], p['truth_a'][:n], p['classical_a'][:n], p['fused_a'][:n],
                             q['fused_a'][:n]])
    sel = np.arange(0, n, a.every)
    np.savetxt(os.path.join(a.out_dir, 'fig5_series.csv'), table[sel], delimiter=',',
               header=','.join(cols), comments='', fmt='%.8g')
    t = table[:, 0]
    mask = np.zeros(n, dtype=bool)
    for t0, t1 in zooms:
        mask |= (t >= t0) & (t <= t1)
    np.savetxt(os.path.join(a.out_dir, 'fig5_zoom.csv'), table[mask], delimiter=',',
               header=','.join(cols), comments='', fmt='%.10g')

    sp = load_shots(a.paper_csv + '.shots.csv')
    sq = {r['seq']: r for r in load_shots(a.qfusion_csv + '.shots.csv')}
    with open(os.path.join(a.out_dir, 'fig5_shots.csv'), 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['t', 'true_a_eff', 'a_wrapped', 'paper_a_q', 'paper_decision', 'paper_wrong',
                    'qfusion_a_q', 'qfusion_decision', 'qfusion_wrong'])
        for r in sp:
            rq = sq.get(r['seq'])
            if rq is None:
                continue
            aq = float(r['a_quantum'])
            wrapped = aq - PERIOD * np.round(aq / PERIOD)
            w.writerow([r['t_trigger'], '%.10g' % float(r['true_a_eff']), '%.8g' % wrapped,
                        '%.10g' % aq, r['decision'], r['wrong'],
                        '%.10g' % float(rq['a_quantum']), rq['decision'], rq['wrong']])
    print('fig5_series: %d samples -> %d (every %d), %d zoom samples, %d shots'
          % (n, len(sel), a.every, int(mask.sum()), len(sp)), file=sys.stderr)


if __name__ == '__main__':
    main()
