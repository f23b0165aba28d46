#!/usr/bin/python3
"""The output blend's trade-off (filter.output_bias_tau_s): for each time
constant, the fused/classical Allan ratio of the 6 h static run (qfusion
mode) and, on figs6-8's qfusion case, the fused velocity RMS at 1000 s and
the output bias's RMS error against its predicted sigma. Writes a JSON and
a figure.

  scripts/allan_tradeoff.py --sim build/host/sim/qfusion-sim \
      --json docs/results/allan_tradeoff.json --fig docs/results/figures/allan_tradeoff.png

The static run uses --no-fringe-estimate: on a platform at rest every shot
sits at the same fringe phase, where the fringe offset and the bias cannot
be told apart (docs/method.md, "The output's short-term stability").
About two minutes on two cores with the default grid.
"""
import argparse
import json
import os
import subprocess
import tempfile

import matplotlib
import numpy as np
from scipy.signal import lfilter

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TAUS = [0, 5, 20, 50, 70, 100, 150, 200, 500, 1000]
DEFAULT_TAU = 100.0  # filter.output_bias_tau_s in config.hpp
READ_TAUS = [1.28, 5.12, 10.24, 20.48, 40.96]  # the octave taus nearest 1.28/5/10/20/40 s


def allan_ratios(sim, tau_s, hours, tmp):
    out = os.path.join(tmp, f"allan_{tau_s:g}.json")
    subprocess.run([sim, "allan", "--quiet", "--mode", "qfusion", "--no-fringe-estimate", "--hours", str(hours),
                    "--output-bias-tau", str(tau_s), "--json", out], check=True)
    d = json.load(open(out))
    c, f = d["classical"], d["modes"]["qfusion"]["fused"]
    ratio = {round(t, 2): a / c["adev"][c["tau"].index(t)] for t, a in zip(f["tau"], f["adev"])}
    return ratio, d["modes"]["qfusion"]["shots"]


def montecarlo(sim, tau_s, runs, tmp):
    prefix = os.path.join(tmp, f"mc_{tau_s:g}")
    subprocess.run([sim, "montecarlo", "--study", "figs6-8", "--cases", "qfusion", "--runs", str(runs), "--quiet",
                    "--output-bias-tau", str(tau_s), "--out", prefix], check=True)
    cp = json.load(open(prefix + ".json"))["cases"][0]["checkpoints"][-1]
    return {"t_s": cp["t_s"], "velocity_rms": cp["fused"]["velocity"],
            "velocity_sigma": cp["predicted"]["velocity_sigma"],
            "accel_rms": cp["fused"]["accel"], "accel_sigma": cp["predicted"]["accel_sigma"],
            "bias_rms": cp["bias_error_rms"], "bias_sigma": cp["predicted"]["bias_sigma"]}


def consistent_velocity(sim, taus, runs, tmp):
    """What the blend would cost if the navigation integrated the blended
    output instead of the filter's bias: the same runs (qfusion-sim run, the
    figs6-8 scenario, 1000 s), the output bias blended here exactly as the
    engine does (first-order, from the first accepted shot), and the
    velocity error plus the integral of the lag (b_hat - b_out) dt. Returns
    the fused velocity RMS at 1000 s over the runs for each tau."""
    sq = {t: 0.0 for t in taus}
    for run in range(runs):
        out = os.path.join(tmp, f"run_{run}.csv")
        # Blend off: bias_est is then the filter's own bias.
        subprocess.run([sim, "run", "--quiet", "--duration", "1000", "--run-index", str(run), "--output-bias-tau", "0",
                        "--csv", out], check=True)
        with open(out) as f:
            cols = f.readline().strip().split(",")
        use = [cols.index(c) for c in ("t", "truth_v", "fused_v", "bias_est")]
        t, truth_v, fused_v, b = np.loadtxt(out, delimiter=",", skiprows=1, usecols=use, unpack=True)
        e_v = fused_v[-1] - truth_v[-1]
        k0 = int(np.argmax(b != 0.0))
        dt = t[1] - t[0]
        for tau in taus:
            if tau <= 0:
                sq[tau] += e_v * e_v
                continue
            alpha = 1.0 - np.exp(-dt / tau)
            b_out = b.copy()
            b_out[k0:], _ = lfilter([alpha], [1.0, alpha - 1.0], b[k0:], zi=[(1.0 - alpha) * b[k0]])
            lag = b - b_out  # the blended navigation's acceleration is higher by this
            v_lag = np.sum(0.5 * (lag[1:] + lag[:-1]) * np.diff(t))
            sq[tau] += (e_v + v_lag) ** 2
        os.remove(out)
    return {t: float(np.sqrt(sq[t] / runs)) for t in taus}


def plot(points, runs, consistent_runs, fig_path):
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for p in points:
        if p["output_bias_tau_s"] in (0, 20, 100, 500):
            ax1.semilogx(p["allan_tau_s"], p["allan_ratio"], marker=".", label=f"T = {p['output_bias_tau_s']:g} s")
    ax1.axhline(1.05, color="k", ls="--", lw=0.8, label="goal 1.05")
    ax1.axvline(40, color="grey", ls=":", lw=0.8)
    ax1.set_xlabel("Allan tau [s]")
    ax1.set_ylabel("fused / classical Allan deviation")
    ax1.set_ylim(0, 1.4)
    ax1.set_title("6 h static run, qfusion mode")
    ax1.legend(fontsize=8)
    ts = [max(p["output_bias_tau_s"], 1.0) for p in points]
    ax2.semilogx(ts, [p["max_ratio_tau_le_40"] for p in points], "o-", label="max Allan ratio, tau <= 40 s")
    base = points[0]["figs6_8"]
    ax2.semilogx(ts, [p["figs6_8"]["velocity_rms"] / base["velocity_rms"] for p in points], "s-",
                 label="fused v RMS at 1000 s / off")
    ax2.semilogx(ts, [p["figs6_8"]["bias_rms"] / base["bias_rms"] for p in points], "^-",
                 label="output bias RMS at 1000 s / off")
    c0 = points[0]["velocity_rms_if_navigation_blended"]
    ax2.semilogx(ts, [p["velocity_rms_if_navigation_blended"] / c0 for p in points], "x:",
                 label=f"v RMS if the navigation integrated the blended output / off ({consistent_runs} runs)")
    ax2.axhline(1.05, color="k", ls="--", lw=0.8)
    ax2.axvline(DEFAULT_TAU, color="grey", ls=":", lw=0.8)
    ax2.text(DEFAULT_TAU, 0.5, " default", color="grey", fontsize=8, transform=ax2.get_xaxis_transform())
    ax2.set_xlabel("filter.output_bias_tau_s [s] (0 plotted at 1)")
    ax2.set_ylabel("ratio")
    ax2.set_yscale("log")
    ax2.set_title(f"trade-off (figs6-8 qfusion, {runs} runs)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(fig_path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sim", default="build/host/sim/qfusion-sim")
    ap.add_argument("--json", required=True)
    ap.add_argument("--fig", required=True)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--hours", type=float, default=6.0)
    ap.add_argument("--taus", type=float, nargs="*", default=TAUS)
    ap.add_argument("--consistent-runs", type=int, default=40,
                    help="runs of the variant whose navigation integrates the blended output")
    ap.add_argument("--plot-only", action="store_true", help="redraw the figure from an existing --json")
    a = ap.parse_args()
    if a.plot_only:
        d = json.load(open(a.json))
        plot(d["points"], d["runs"], d["consistent_runs"], a.fig)
        return
    points = []
    with tempfile.TemporaryDirectory() as tmp:
        consistent = consistent_velocity(a.sim, a.taus, a.consistent_runs, tmp)
        for t in a.taus:
            ratio, shots = allan_ratios(a.sim, t, a.hours, tmp)
            mc = montecarlo(a.sim, t, a.runs, tmp)
            taus = sorted(ratio)
            points.append({"output_bias_tau_s": t, "allan_tau_s": taus, "allan_ratio": [ratio[x] for x in taus],
                           "allan_ratio_read": {f"{x:g}": ratio[x] for x in READ_TAUS},
                           "max_ratio_tau_le_40": max(ratio[x] for x in taus if x <= 41.0),
                           "static_shots": shots, "figs6_8": mc,
                           "velocity_rms_if_navigation_blended": consistent[t]})
            print(f"tau {t:g} s: max Allan ratio (tau <= 40 s) {points[-1]['max_ratio_tau_le_40']:.3f}, "
                  f"v RMS {mc['velocity_rms']:.4f} m/s (blended navigation {consistent[t]:.4f}), bias RMS {mc['bias_rms']:.2e} (sigma {mc['bias_sigma']:.2e})")
    with open(a.json, "w") as f:
        json.dump({"study": "allan_tradeoff", "runs": a.runs, "hours": a.hours,
                   "consistent_runs": a.consistent_runs, "points": points}, f, indent=1)

    plot(points, a.runs, a.consistent_runs, a.fig)


if __name__ == "__main__":
    main()
