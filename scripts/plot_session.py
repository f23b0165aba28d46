#!/usr/bin/python3
"""Draws a qfusiond session from qfusion-replay's CSVs.

    scripts/plot_session.py FUSED.csv [--shots FUSED.csv.shots.csv] -o OUT.png

FUSED.csv is `qfusion-replay --csv FUSED.csv` (one row per engine output),
the shots file its FUSED.csv.shots.csv (taken from beside it by default).
Four panels over the session's time (s from its first sample):
  1. the fused acceleration with its 1-sigma band;
  2. the bias estimate the output applies, and each shot's filter bias
     +- its sigma;
  3. every shot's decision (accepted or the refusal's reason), with counts;
  4. the fringe index n of each accepted shot (and the output's).
Prints one summary line: samples, span, shots and the count per decision.
Exit: 0, 2 for missing or unreadable input (a clear message).
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

# hal::ShotDecision's names (core/src/counters.cpp), accepted first.
DECISIONS = ["accepted", "ambiguous", "residual", "innovation-gate", "low-slope", "prior-too-wide",
             "bad-readout", "no-classical", "inconsistent", "missing-readout"]
MAX_POINTS = 20000  # per trace: longer sessions are drawn as a min/max envelope


def fail(msg):
    print("plot_session: " + msg, file=sys.stderr)
    sys.exit(2)


def read_csv(path, need):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail("%s: %s" % (path, e.strerror))
    if rows and any(k not in rows[0] for k in need):
        fail("%s: not a qfusion-replay CSV (needs columns %s)" % (path, ", ".join(need)))
    return rows


def column(rows, key):
    out = np.empty(len(rows))
    for i, r in enumerate(rows):
        try:
            out[i] = float(r[key])
        except (TypeError, ValueError):
            out[i] = math.nan
    return out


def envelope(t, *ys):
    """At most MAX_POINTS points: per bucket its first time and each y's min and max."""
    if len(t) <= MAX_POINTS:
        return (t,) + tuple((y, y) for y in ys)
    k = int(math.ceil(len(t) / (MAX_POINTS / 2)))
    n = len(t) // k * k
    tb = t[:n:k]
    res = [tb]
    for y in ys:
        yb = y[:n].reshape(-1, k)
        with np.errstate(all="ignore"):
            res.append((np.nanmin(yb, axis=1), np.nanmax(yb, axis=1)))
    return tuple(res)


def main():
    ap = argparse.ArgumentParser(description="Draw a replayed qfusiond session (qfusion-replay --csv).")
    ap.add_argument("fused", help="qfusion-replay --csv FILE")
    ap.add_argument("--shots", help="the shot statuses (default: FILE.shots.csv)")
    ap.add_argument("-o", "--out", required=True, help="PNG to write")
    ap.add_argument("--title", default=None)
    a = ap.parse_args()
    shots_path = a.shots or a.fused + ".shots.csv"

    fused = read_csv(a.fused, ["t_ns", "accel", "accel_sigma", "bias", "fringe"])
    if not fused:
        fail("%s: no rows (an empty session)" % a.fused)
    shots = read_csv(shots_path, ["t_trigger_ns", "decision", "fringe", "bias", "bias_sigma"]) \
        if os.path.exists(shots_path) else []

    t_ns = column(fused, "t_ns")
    t0 = t_ns[0]
    t = (t_ns - t0) * 1e-9
    acc, sig, bias, fringe = (column(fused, k) for k in ("accel", "accel_sigma", "bias", "fringe"))
    st = (column(shots, "t_trigger_ns") - t0) * 1e-9 if shots else np.array([])
    decisions = [r["decision"] for r in shots]
    counts = {d: decisions.count(d) for d in DECISIONS}
    for d in decisions:  # a name this script does not know still shows
        if d not in counts:
            counts[d] = decisions.count(d)

    fig, ax = plt.subplots(4, 1, figsize=(11, 10), sharex=True,
                           gridspec_kw={"height_ratios": [3, 2, 1.6, 1.4]})
    te, (alo, ahi), (lo_s, _), (_, hi_s) = envelope(t, acc, acc - sig, acc + sig)
    ax[0].fill_between(te, lo_s, hi_s, color="tab:blue", alpha=0.25, lw=0, label="±1σ (accel_sigma)")
    if len(te) == len(t):
        ax[0].plot(t, acc, color="tab:blue", lw=0.6, label="fused acceleration")
    else:
        ax[0].fill_between(te, alo, ahi, color="tab:blue", lw=0.6, label="fused acceleration (min/max)")
    ax[0].set_ylabel("m/s²")
    # The sigma itself, on its own (log) scale: the band is thinner than the
    # classical noise once the bias has converged.
    tw = ax[0].twinx()
    te, (_, shi) = envelope(t, sig)
    tw.semilogy(te, shi, color="0.4", lw=0.8, ls="--", label="accel_sigma (right)")
    tw.set_ylabel("σ m/s²", color="0.4")
    h0, l0 = ax[0].get_legend_handles_labels()
    h1, l1 = tw.get_legend_handles_labels()
    ax[0].legend(h0 + h1, l0 + l1, loc="upper left", fontsize=8)

    te, (blo, bhi) = envelope(t, bias)
    ax[1].plot(te, bhi, color="tab:orange", lw=0.8, label="output bias")
    if shots:
        sb, ss = column(shots, "bias"), column(shots, "bias_sigma")
        ax[1].errorbar(st, sb, yerr=ss, fmt="o", ms=3, color="k", lw=0.8, capsize=2,
                       label="filter bias after each shot ±1σ")
    ax[1].set_ylabel("bias m/s²")
    ax[1].legend(loc="lower right", fontsize=8)

    shown = [d for d in counts if counts[d] > 0] or ["accepted"]
    for i, d in enumerate(shown):
        x = [st[j] for j, dd in enumerate(decisions) if dd == d]
        ax[2].scatter(x, [i] * len(x), s=14, marker="|" if d != "accepted" else "o",
                      color="tab:green" if d == "accepted" else "tab:red")
    ax[2].set_yticks(range(len(shown)))
    ax[2].set_yticklabels(["%s (%d)" % (d, counts[d]) for d in shown], fontsize=8)
    ax[2].set_ylim(-0.7, len(shown) - 0.3)
    ax[2].set_ylabel("decision")

    te, (_, fhi) = envelope(t, fringe)
    ax[3].step(te, fhi, where="post", color="tab:purple", lw=0.8, label="output's fringe n")
    if shots:
        acc_i = [j for j, d in enumerate(decisions) if d == "accepted"]
        ax[3].plot(st[acc_i], column(shots, "fringe")[acc_i], "o", ms=3, color="k", label="accepted shot's n")
    ax[3].set_ylabel("fringe n")
    ax[3].yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax[3].set_xlabel("time from the first sample (s)")
    ax[3].legend(loc="upper left", fontsize=8)

    span = t[-1] if len(t) else 0.0
    title = a.title or os.path.basename(a.fused)
    fig.suptitle("%s: %d samples over %.1f s, %d shots (%d accepted)"
                 % (title, len(t), span, len(shots), counts.get("accepted", 0)), fontsize=11)
    fig.tight_layout()
    try:
        fig.savefig(a.out, dpi=100)
    except OSError as e:
        fail("%s: %s" % (a.out, e.strerror))
    print("session: samples %d span_s %.3f shots %d %s" % (
        len(t), span, len(shots), " ".join("%s %d" % (d, counts[d]) for d in counts)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
