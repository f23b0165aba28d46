#!/usr/bin/python3
"""Thins a `qfusion-sim montecarlo` JSON (docs/montecarlo-schema.md) for
committing under docs/results/: every per-bin curve keeps the first `--head`
bins and then every k-th bin (k chosen so that about `--points` remain), the
checkpoint bins are always kept, and every number is rounded to
`--digits` significant digits. The checkpoints, fringe totals and run_info
are kept whole. The full output stays where the runner wrote it.

  thin_mc_json.py IN.json OUT.json [--points 250] [--head 20] [--digits 6]
"""
import argparse
import json
import math


def round_sig(x, digits):
    if isinstance(x, bool) or not isinstance(x, float):
        return x
    if x == 0.0 or not math.isfinite(x):
        return x
    return float('%.*g' % (digits, x))


def walk(obj, fn):
    if isinstance(obj, dict):
        return {k: walk(v, fn) for k, v in obj.items()}
    if isinstance(obj, list):
        return [walk(v, fn) for v in obj]
    return fn(obj)


def thin_case(case, keep):
    n = len(case['t_s'])

    def pick(v):
        if isinstance(v, list) and len(v) == n:
            return [v[i] for i in keep]
        if isinstance(v, dict):
            return {k: pick(x) for k, x in v.items()}
        return v

    for key in ('t_s', 'rms', 'rms_bin', 'predicted', 'bias_error_rms', 'smoothed'):
        if key in case:
            case[key] = pick(case[key])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('inp')
    ap.add_argument('out')
    ap.add_argument('--points', type=int, default=250)
    ap.add_argument('--head', type=int, default=20)
    ap.add_argument('--digits', type=int, default=6)
    a = ap.parse_args()
    with open(a.inp) as f:
        d = json.load(f)
    kept = None
    for case in d['cases']:
        t = case['t_s']
        n = len(t)
        step = max(1, int(math.ceil((n - a.head) / max(1, a.points - a.head))))
        keep = set(range(min(a.head, n)))
        keep.update(range(a.head + step - 1, n, step))
        keep.add(n - 1)
        for cp in d.get('checkpoints_s', []):
            i = min(range(n), key=lambda j: abs(t[j] - cp))
            keep.add(i)
        keep = sorted(keep)
        thin_case(case, keep)
        kept = (len(keep), n)
    d = walk(d, lambda x: round_sig(x, a.digits))
    if kept:
        d['thinned'] = {'bins_kept': kept[0], 'bins': kept[1], 'digits': a.digits,
                        'note': 'curves thinned and rounded by scripts/thin_mc_json.py; checkpoints, fringes and '
                                'run_info whole; the full output is in the build tree'}
    with open(a.out, 'w') as f:
        json.dump(d, f, separators=(',', ':'))
        f.write('\n')


if __name__ == '__main__':
    main()
