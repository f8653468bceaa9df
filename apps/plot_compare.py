#!/usr/bin/env python3
"""Overlay plots for a follow_compare folder: one PNG per scenario, every controller's first seed.

Usage: plot_compare.py DIR   (DIR holds results.csv and runs/<scenario>/<controller>/seed<N>/)
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def first_runs(out_dir):
    """{scenario: [(controller, seed), ...]} in results.csv order, first seed of each."""
    picked = {}
    with open(os.path.join(out_dir, "results.csv")) as f:
        for row in csv.DictReader(f):
            runs = picked.setdefault(row["scenario"], [])
            if all(c != row["controller"] for c, _ in runs):
                runs.append((row["controller"], row["seed"]))
    return picked


def plot_scenario(out_dir, scenario, runs):
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for controller, seed in runs:
        run_dir = os.path.join(out_dir, "runs", scenario, controller, "seed" + seed)
        trace = np.genfromtxt(os.path.join(run_dir, "trace.csv"), delimiter=",", names=True)
        with open(os.path.join(run_dir, "summary.json")) as f:
            summary = json.load(f)
        cam, H = summary["camera"], summary["H_px"]
        t = trace["t"]
        curves = [trace["true_u_px"] - cam["cx_px"], trace["true_v_px"] - cam["cy_px"],
                  trace["true_v_px"] - trace["true_v2_px"] - H, trace["V_r_mps"]]
        for ax, y in zip(axes.flat, curves):
            ax.plot(t, y, label=controller, linewidth=1.1)
    for ax, label in zip(axes.flat, ["e_u [px]", "e_v [px]", "e_h = h - H [px]", "V_r [m/s]"]):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("%s: true image errors and base speed (first seed)" % scenario, fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, scenario + ".png"), dpi=100)
    plt.close(fig)


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    for scenario, runs in first_runs(argv[1]).items():
        plot_scenario(argv[1], scenario, runs)


if __name__ == "__main__":
    main(sys.argv)
