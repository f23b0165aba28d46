#!/usr/bin/python3
"""Per-run checks of the stress studies (docs/RESULTS.md, "The field goals").

Reads the --keep-runs files of the Monte Carlo stress studies and writes, per
qfusion case, what the aggregate JSON cannot say: the worst |fused velocity
error| / (that run's own fused_velocity_sigma) over the runs and the
checkpoints, and how many run-checkpoints exceed 5.

  scripts/stress_runs.py --out docs/results/stress_runs.json BUILD/results/montecarlo_vibration.runs.csv ...
"""
import argparse
import csv
import json
import os

CHECKPOINTS = (10.0, 100.0, 500.0, 1000.0)
LIMIT = 5.0


def summarise(path):
    cases = {}
    with open(path, newline='') as f:
        for row in csv.DictReader(f):
            t = float(row['t_s'])
            if not any(abs(t - c) < 1e-6 for c in CHECKPOINTS):
                continue
            sigma = float(row['fused_velocity_sigma'])
            z = abs(float(row['fused_velocity'])) / sigma if sigma > 0 else float('inf')
            c = cases.setdefault(row['case'], {'checks': 0, 'over_5_sigma': 0, 'worst_z': 0.0})
            c['checks'] += 1
            c['over_5_sigma'] += 1 if z > LIMIT else 0
            c['worst_z'] = max(c['worst_z'], z)
    return cases


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', required=True)
    ap.add_argument('runs', nargs='+', help='PREFIX.runs.csv files (montecarlo_STUDY.runs.csv)')
    a = ap.parse_args()
    out = {}
    for p in a.runs:
        if not os.path.exists(p):
            raise SystemExit('stress_runs: %s not found (run montecarlo with --keep-runs)' % p)
        study = os.path.basename(p)[len('montecarlo_'):-len('.runs.csv')]
        out[study] = {k: v for k, v in summarise(p).items() if not k.startswith('paper')}
    with open(a.out, 'w') as f:
        json.dump(out, f, indent=1, sort_keys=True)
        f.write('\n')


if __name__ == '__main__':
    main()
