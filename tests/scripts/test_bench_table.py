#!/usr/bin/env python3
"""scripts/bench_table.py on synthetic Google Benchmark reports: --strict
exits 1 exactly when a target is missed (or a benchmark errored), the
per-call distribution columns come from the p50/p99/max counters, and a
report without aggregates is refused. Standard library only."""
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TABLE = os.path.join(HERE, "..", "..", "scripts", "bench_table.py")


def agg(name, aggregate, real_time, **counters):
    row = {"name": f"{name}_{aggregate}", "run_name": name, "run_type": "aggregate",
           "aggregate_name": aggregate, "repetitions": 9, "real_time": real_time,
           "cpu_time": real_time, "time_unit": "ns"}
    row.update(counters)
    return row


def report(*benchmarks):
    return {"context": {"host_name": "t", "num_cpus": 2, "mhz_per_cpu": 1}, "benchmarks": list(benchmarks)}


def run(rep, *args):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(rep, f)
        path = f.name
    try:
        p = subprocess.run([sys.executable, TABLE, path, *args], capture_output=True, text=True)
        return p.returncode, p.stdout + p.stderr
    finally:
        os.unlink(path)


failures = 0


def check(cond, what, out=""):
    global failures
    if not cond:
        failures += 1
        print(f"FAIL: {what}\n{out}")
    else:
        print(f"ok: {what}")


met = report(agg("engine/on_classical", "median", 1000.0, batch=100, target_ns=20.0),
             agg("engine/on_classical", "cv", 0.01))
rc, out = run(met, "--strict")
check(rc == 0 and "1 of 1 targets met" in out, "met target, --strict: exit 0", out)
check(" 10.0 " in out, "batch counter divides the iteration time (1000 ns / 100 = 10.0)", out)

missed = report(agg("engine/shot", "median", 600.0, target_ns=500.0, p50_ns=590.0, p99_ns=1500.0,
                    max_ns=40000.0))
rc, out = run(missed, "--strict")
check(rc == 1 and "FAIL" in out and "1 missed" in out, "missed target, --strict: exit 1", out)
rc, out = run(missed)
check(rc == 0 and "FAIL" in out, "missed target without --strict: reported, exit 0", out)
check("590" in out and "1500" in out and "40000" in out, "p50 / p99 / max columns from the counters", out)

# The tail: p99 at most 3x p50 (TAIL_LIMIT), on a row with a target and on
# a per-call row without one.
long_tail = report(agg("engine/shot", "median", 200.0, target_ns=250.0, p50_ns=190.0, p99_ns=800.0,
                       max_ns=9000.0))
rc, out = run(long_tail, "--strict")
check(rc == 1 and "FAIL (tail)" in out and "4.21" in out, "median met but p99/p50 = 4.21 > 3: missed", out)
short_tail = report(agg("engine/shot", "median", 200.0, target_ns=250.0, p50_ns=190.0, p99_ns=500.0,
                        max_ns=9000.0),
                    agg("engine/on_classical/per_call", "median", 12.0, p50_ns=10.0, p99_ns=40.0,
                        max_ns=900.0))
rc, out = run(short_tail, "--strict")
check(rc == 1 and "1 of 2 targets met" in out, "p99/p50 2.63 passes; a per-call row at 4.0 fails", out)

errored = report({"name": "engine/shot", "run_name": "engine/shot", "run_type": "iteration",
                  "error_occurred": True, "error_message": "the readout did not complete"})
rc, out = run(errored, "--strict")
check(rc == 1 and "ERROR" in out, "an errored benchmark counts as missed under --strict", out)

rc, out = run(report(), "--strict")
check(rc == 2, "no aggregate rows: refused (exit 2)", out)

print(f"{failures} failed")
sys.exit(1 if failures else 0)
