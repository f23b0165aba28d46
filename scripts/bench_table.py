#!/usr/bin/env python3
"""Summarise a Google Benchmark JSON report as a table of medians vs targets.

    scripts/bench_table.py build/bench/bench.json [--strict]

Reads the aggregate rows (run with --benchmark_repetitions=N
--benchmark_report_aggregates_only=true). For each benchmark it prints the
median time per call in ns, the spread across repetitions (coefficient of
variation), the target from the benchmark's `target_ns` counter if it has one,
the ratio median/target and pass/fail. A benchmark with a `batch` counter
reports per-iteration time for `batch` calls; the table divides by it. A
benchmark that times every call on its own (counters p50_ns, p99_ns, max_ns)
also gets the distribution per call: the median over repetitions of each
repetition's p50, p99 and max, and the tail ratio p99/p50, which must be at
most TAIL_LIMIT (3: a call in a hundred may take three times the typical one,
no more) or the row fails.

Exit status: 0, or with --strict 1 when a target is missed. Standard library only.
"""

import argparse
import json
import re
import sys

UNIT_TO_NS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}
TAIL_LIMIT = 3.0


def load(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def collect(report):
    """Returns {name: {"median": row, "cv": row, ...}} in report order."""
    rows = {}
    order = []
    for b in report.get("benchmarks", []):
        if b.get("error_occurred"):
            agg = "error"
        elif b.get("run_type") == "aggregate":
            agg = b.get("aggregate_name", "")
        else:
            continue
        name = b.get("run_name", b["name"])
        if name not in rows:
            rows[name] = {}
            order.append(name)
        rows[name].setdefault(agg, b)
    return [(n, rows[n]) for n in order]


def display_name(name):
    """Drops the run-option suffixes Google Benchmark appends to a name."""
    return re.sub(r"/(manual_time|real_time|process_time|iterations:\d+|min_time:[0-9.]+s?"
                  r"|repeats:\d+|threads:\d+)(?=/|$)", "", name)


def per_call_ns(row):
    t = float(row["real_time"]) * UNIT_TO_NS.get(row.get("time_unit", "ns"), 1.0)
    batch = float(row.get("batch", 1.0)) or 1.0
    return t / batch


def fmt_ns(x):
    if x >= 1e5:
        return f"{x:,.0f}"
    if x >= 100:
        return f"{x:.0f}"
    if x >= 10:
        return f"{x:.1f}"
    return f"{x:.2f}"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", help="Google Benchmark --benchmark_out JSON file")
    ap.add_argument("--strict", action="store_true", help="exit 1 when a target is missed")
    args = ap.parse_args(argv)

    try:
        report = load(args.json)
    except (OSError, ValueError) as e:
        print(f"bench_table: cannot read {args.json}: {e}", file=sys.stderr)
        return 2
    rows = collect(report)
    if not rows:
        print(f"bench_table: no aggregate rows in {args.json} "
              "(run with --benchmark_repetitions=N)", file=sys.stderr)
        return 2

    ctx = report.get("context", {})
    reps = None
    table = []
    met = 0
    missed = 0
    for run_name, aggs in rows:
        name = display_name(run_name)
        if "error" in aggs:
            table.append((name, "-", "", "", "", "", "", "-", "-",
                          "ERROR: " + aggs["error"].get("error_message", "")))
            missed += 1
            continue
        med = aggs.get("median")
        if med is None:
            continue
        reps = med.get("repetitions", reps)
        m = per_call_ns(med)
        cv = aggs.get("cv")
        cv_s = f"{100.0 * float(cv['real_time']):.1f}%" if cv is not None else ""
        dist = tuple(fmt_ns(float(med[k])) if k in med else "" for k in ("p50_ns", "p99_ns", "max_ns"))
        tail = None
        if float(med.get("p50_ns", 0.0)) > 0.0 and "p99_ns" in med:
            tail = float(med["p99_ns"]) / float(med["p50_ns"])
        tail_s = f"{tail:.2f}" if tail is not None else ""
        tail_ok = tail is None or tail <= TAIL_LIMIT
        target = med.get("target_ns")
        if target:
            target = float(target)
            ratio = m / target
            ok = ratio <= 1.0 and tail_ok
            result = "pass" if ok else ("FAIL" if ratio > 1.0 else "FAIL (tail)")
            met += 1 if ok else 0
            missed += 0 if ok else 1
            table.append((name, fmt_ns(m), cv_s) + dist + (tail_s, fmt_ns(target), f"{ratio:.2f}", result))
        elif tail is not None:
            met += 1 if tail_ok else 0
            missed += 0 if tail_ok else 1
            table.append((name, fmt_ns(m), cv_s) + dist + (tail_s, "-", "-", "pass" if tail_ok else "FAIL (tail)"))
        else:
            table.append((name, fmt_ns(m), cv_s) + dist + (tail_s, "-", "-", "-"))

    header = ("benchmark", "median ns", "cv", "p50 ns", "p99 ns", "max ns", "p99/p50", "target ns",
              "ratio", "result")
    widths = [max(len(str(r[i])) for r in [header] + table) for i in range(len(header))]
    aligns = ["<", ">", ">", ">", ">", ">", ">", ">", ">", "<"]

    def line(r):
        return "  ".join(f"{str(c):{a}{w}}" for c, a, w in zip(r, aligns, widths)).rstrip()

    host = ctx.get("host_name", "?")
    cpus = ctx.get("num_cpus", "?")
    mhz = ctx.get("mhz_per_cpu", "?")
    loadavg = ctx.get("load_avg") or []
    load_s = f"; load avg {', '.join(f'{x:.2f}' for x in loadavg)}" if loadavg else ""
    print(f"# {host}: {cpus} CPUs @ {mhz} MHz{load_s}; median of {reps or '?'} repetitions; "
          "cv = spread across repetitions; p50/p99/max: per call, timed one by one; "
          f"p99/p50 at most {TAIL_LIMIT:g}")
    print(line(header))
    print(line(tuple("-" * w for w in widths)))
    for r in table:
        print(line(r))
    print()
    print(f"{met} of {met + missed} targets met" + ("" if missed == 0 else f", {missed} missed"))
    return 1 if (args.strict and missed) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
