#!/usr/bin/python3
"""Plots a qfusion-sim sweep (schema qfusion.sweep, docs/montecarlo-schema.md).

One swept key: the fused velocity and position RMS against the parameter,
one curve per report time (the classical sensor alone dashed). Two keys: heat
maps of the fused velocity and position RMS at one report time (--at, default
the last). More keys: give --fix KEY=VALUE for all but one or two.

  plot_sweep.py SWEEP.json OUT.png [--at T] [--fix KEY=VALUE ...]
"""
import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402


def numeric(values):
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def wide(values):
    """Positive numbers over more than a decade: a log axis."""
    return numeric(values) and min(values) > 0 and max(values) / min(values) > 10


def select(doc, fixed):
    """The points whose fixed keys have the given values, and the free key indices."""
    keys = [k["key"] for k in doc["keys"]]
    want = {}
    for f in fixed:
        k, _, v = f.partition("=")
        if k not in keys:
            sys.exit(f"plot_sweep.py: --fix {k}: not a swept key ({', '.join(keys)})")
        want[keys.index(k)] = v
    free = [i for i in range(len(keys)) if i not in want]
    if len(free) not in (1, 2):
        sys.exit(f"plot_sweep.py: {len(free)} free keys: fix all but one or two with --fix KEY=VALUE")
    pts = [p for p in doc["points"]
           if all(str(p["values"][i]) == v or repr(p["values"][i]) == v for i, v in want.items())]
    if not pts:
        sys.exit("plot_sweep.py: no point matches --fix")
    return keys, free, pts


def curves(doc, keys, k, pts, out):
    xs = doc["keys"][k]["values"]
    pos = {str(v): i for i, v in enumerate(xs)}
    x = np.array(xs if numeric(xs) else range(len(xs)), dtype=float)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, qty, label in ((axes[0], "velocity", "velocity RMS [m/s]"), (axes[1], "position", "position RMS [m]")):
        for j, t in enumerate(doc["at_s"]):
            fused = np.full(len(xs), np.nan)
            classical = np.full(len(xs), np.nan)
            for p in pts:
                i = pos[str(p["values"][k])]
                fused[i] = p["at"][j][qty + "_rms"]
                classical[i] = p["at"][j]["classical_" + qty + "_rms"]
            line, = ax.plot(x, fused, "o-", label=f"fused, t = {t:g} s")
            ax.plot(x, classical, "--", color=line.get_color(), alpha=0.6, label=f"classical alone, t = {t:g} s")
        ax.set_yscale("log")
        if wide(xs):
            ax.set_xscale("log")
        if not numeric(xs):
            ax.set_xticks(x, [str(v) for v in xs])
        ax.set_xlabel(keys[k])
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{doc['config']}: {doc['runs']} runs per point (common random numbers)", fontsize=10)
    fig.savefig(out, dpi=110)


def heatmaps(doc, keys, free, pts, at, out):
    j = min(range(len(doc["at_s"])), key=lambda i: abs(doc["at_s"][i] - at)) if at is not None else len(doc["at_s"]) - 1
    ky, kx = free
    ys, xs = doc["keys"][ky]["values"], doc["keys"][kx]["values"]
    py, px = {str(v): i for i, v in enumerate(ys)}, {str(v): i for i, v in enumerate(xs)}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    for ax, qty, label in ((axes[0], "velocity", "fused velocity RMS [m/s]"),
                           (axes[1], "position", "fused position RMS [m]")):
        z = np.full((len(ys), len(xs)), np.nan)
        for p in pts:
            z[py[str(p["values"][ky])], px[str(p["values"][kx])]] = p["at"][j][qty + "_rms"]
        finite = z[np.isfinite(z) & (z > 0)]
        norm = LogNorm(vmin=finite.min(), vmax=finite.max()) if finite.size and finite.max() > finite.min() else None
        im = ax.imshow(z, origin="lower", aspect="auto", norm=norm, cmap="viridis")
        for (r, c), v in np.ndenumerate(z):
            if np.isfinite(v):
                bright = norm is not None and norm(v) > 0.6  # viridis is light at the top
                ax.text(c, r, f"{v:.2g}", ha="center", va="center", fontsize=8, color="k" if bright else "w")
        ax.set_xticks(range(len(xs)), [f"{v:g}" if numeric(xs) else str(v) for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" if numeric(ys) else str(v) for v in ys])
        ax.set_xlabel(keys[kx])
        ax.set_ylabel(keys[ky])
        ax.set_title(f"{label} at t = {doc['at_s'][j]:g} s", fontsize=10)
        fig.colorbar(im, ax=ax)
    fig.suptitle(f"{doc['config']}: {doc['runs']} runs per point (common random numbers)", fontsize=10)
    fig.savefig(out, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json")
    ap.add_argument("png")
    ap.add_argument("--at", type=float, help="report time of the heat maps [s] (default: the last)")
    ap.add_argument("--fix", action="append", default=[], help="KEY=VALUE: hold a swept key at one value")
    a = ap.parse_args()
    with open(a.json) as f:
        doc = json.load(f)
    if doc.get("schema") != "qfusion.sweep":
        sys.exit(f"plot_sweep.py: {a.json} is not a qfusion.sweep document")
    keys, free, pts = select(doc, a.fix)
    if len(free) == 1:
        curves(doc, keys, free[0], pts, a.png)
    else:
        heatmaps(doc, keys, free, pts, a.at, a.png)


if __name__ == "__main__":
    main()
