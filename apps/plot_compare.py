#!/usr/bin/env python3
"""Overlay plots for a follow_compare folder: one PNG per scenario.

Usage: plot_compare.py DIR   (DIR holds results.csv and runs/<scenario>/<controller>/seed<N>/)

Each controller (or variant) is drawn over all of its seeds: the mean over the seeds as a line
and the range between the lowest and highest seed as a band. The true image errors count only
while the person is in the image (the trace's in_image column); the image borders are drawn on
the e_u and e_v panels. Every panel spans the whole run.
"""
import csv
import json
import os
import sys
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from plot_follow import camera_of  # noqa: E402  (the same folder: build/bin or the install's)


def runs_by_scenario(out_dir):
    """{scenario: {controller: [seed, ...]}} in results.csv order, every seed."""
    picked = {}
    with open(os.path.join(out_dir, "results.csv")) as f:
        for row in csv.DictReader(f):
            seeds = picked.setdefault(row["scenario"], {}).setdefault(row["controller"], [])
            seeds.append(row["seed"])
    return picked


def load_run(run_dir):
    """(trace, summary), or None for a run that left no trace (a failed run)."""
    trace_path = os.path.join(run_dir, "trace.csv")
    summary_path = os.path.join(run_dir, "summary.json")
    if not (os.path.isfile(trace_path) and os.path.isfile(summary_path)):
        return None
    trace = np.atleast_1d(np.genfromtxt(trace_path, delimiter=",", names=True))
    with open(summary_path) as f:
        return trace, json.load(f)


def curves_of(trace, summary):
    cx, cy, _, _ = camera_of(summary)
    H = summary["H_px"]
    if "in_image" in trace.dtype.names:
        in_image = trace["in_image"] > 0.5
    else:
        in_image = trace["visible"] > 0.5
    masked = lambda x: np.where(in_image, x, np.nan)  # noqa: E731
    return [masked(trace["true_u_px"] - cx), masked(trace["true_v_px"] - cy),
            masked(trace["true_v_px"] - trace["true_v2_px"] - H), trace["V_r_mps"]]


def stack(runs):
    """Seeds x steps per curve, cut to the shortest run."""
    n = min(len(t) for t, _ in runs)
    per_curve = list(zip(*[curves_of(t[:n], s) for t, s in runs]))
    return runs[0][0]["t"][:n], [np.vstack(c) for c in per_curve]


def band(ax, t, values, colour, label):
    # All-NaN columns (nobody in the image at that step) are expected: no warning.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=RuntimeWarning)
        mean = np.nanmean(values, axis=0)
        lo = np.nanmin(values, axis=0)
        hi = np.nanmax(values, axis=0)
    ax.plot(t, mean, color=colour, linewidth=1.2, label=label)
    if values.shape[0] > 1:
        ax.fill_between(t, lo, hi, color=colour, alpha=0.2, linewidth=0)


def plot_scenario(out_dir, scenario, controllers):
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    camera = None
    duration = 0.0
    for k, (controller, seeds) in enumerate(controllers.items()):
        runs = [r for r in (load_run(os.path.join(out_dir, "runs", scenario, controller,
                                                  "seed" + seed)) for seed in seeds) if r]
        if not runs:
            continue
        t, curves = stack(runs)
        camera = camera_of(runs[0][1])
        dt = 1.0 / float(runs[0][1].get("control_hz", 40.0))
        duration = max(duration, float(runs[0][1].get("duration_s", t[-1] + dt)))
        label = "%s (%d seed%s)" % (controller, len(runs), "" if len(runs) == 1 else "s")
        for ax, values in zip(axes, curves):
            band(ax, t, values, "C%d" % (k % 10), label)
    if camera is not None:
        cx, cy, width, height = camera
        for ax, (low, high) in ((axes[0], (-cx, width - cx)), (axes[1], (-cy, height - cy))):
            for value in (low, high):
                ax.axhline(value, color="#444444", linestyle="--", linewidth=0.9,
                           label="image border" if value == low else None)
    for ax, label in zip(axes, ["e_u [px]", "e_v [px]", "e_h = h - H [px]", "V_r [m/s]"]):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
        if duration > 0:
            ax.set_xlim(0.0, duration)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("%s: true image errors (while in the image) and base speed; line: mean over "
                 "seeds, band: lowest to highest seed" % scenario, fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, scenario + ".png"), dpi=100)
    plt.close(fig)


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    for scenario, controllers in runs_by_scenario(argv[1]).items():
        plot_scenario(argv[1], scenario, controllers)


if __name__ == "__main__":
    main(sys.argv)
