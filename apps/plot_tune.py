#!/usr/bin/env python3
"""Pareto plot of a follow_tune sweep: objective against control effort (and solve time).

Usage: plot_tune.py DIR OBJECTIVE BEST_ID   (DIR holds sweep.csv; BEST_ID is the setting
follow_tune wrote to best.yaml)

Every finished setting is a point labelled with its id (the sweep.csv id; all of them up to 60
settings, else the Pareto front and the best); the Pareto front is joined, the best setting is
a star. Settings with a failed run have no objective and are left out (counted in the title).
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MAX_LABELLED = 60

# Units of the objectives follow_tune knows (apps/follow_tune.cc, Objective()).
OBJECTIVE_LABELS = {
    "tracking_px": "tracking [px]: RMS e_u + e_v + e_h + 1000 (1 - visible)",
    "visible_fraction": "-(visible fraction)",
    "control_effort": "control effort [(m/s)^2 + (rad/s)^2]",
    "limit_violations": "limit violations [steps]",
}
EFFORT_LABEL = ("control effort: mean V_r^2 + omega_r^2 + omega_alpha^2 + omega_beta^2\n"
                "[(m/s)^2 + (rad/s)^2]")


def objective_label(objective):
    if objective in OBJECTIVE_LABELS:
        return OBJECTIVE_LABELS[objective]
    for suffix, unit in (("_px", "px"), ("_ms", "ms"), ("_s", "s"), ("_rad", "rad")):
        if objective.endswith(suffix):
            return "%s [%s]" % (objective, unit)
    return objective


def pareto_mask(x, y):
    """Points no other point beats in both x and y (both minimized)."""
    keep = np.ones(len(x), dtype=bool)
    for i in range(len(x)):
        dominated = (x <= x[i]) & (y <= y[i]) & ((x < x[i]) | (y < y[i]))
        keep[i] = not dominated.any()
    return keep


def scatter(ax, ids, x, y, xlabel, objective, best_id):
    ok = np.isfinite(x) & np.isfinite(y)
    ids, x, y = ids[ok], x[ok], y[ok]
    front = pareto_mask(x, y)
    ax.scatter(x, y, s=18, alpha=0.6, label="settings (sweep.csv id)")
    order = np.argsort(x[front])
    ax.plot(x[front][order], y[front][order], "o-", color="C3", markersize=4,
            label="Pareto front")
    best = ids == best_id
    if best.any():
        ax.scatter(x[best], y[best], s=220, marker="*", color="gold", edgecolor="k", zorder=5,
                   label="best (best.yaml): id %d" % best_id)
    labelled = np.ones(len(ids), dtype=bool) if len(ids) <= MAX_LABELLED else (front | best)
    for i in np.flatnonzero(labelled):
        ax.annotate(str(ids[i]), (x[i], y[i]), textcoords="offset points", xytext=(4, 3),
                    fontsize=7, fontweight="bold" if best[i] else "normal")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(objective_label(objective))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def main(argv):
    if len(argv) != 4:
        sys.exit(__doc__)
    out_dir, objective, best_id = argv[1], argv[2], int(argv[3])
    sweep = np.genfromtxt(os.path.join(out_dir, "sweep.csv"), delimiter=",", names=True,
                          deletechars="", missing_values="", filling_values=np.nan)
    sweep = np.atleast_1d(sweep)
    ids = sweep["id"].astype(int)
    timed = np.isfinite(sweep["solve_ms_p99"]).any()
    fig, axes = plt.subplots(1, 2 if timed else 1, figsize=(13 if timed else 7.5, 5.5),
                             squeeze=False)
    scatter(axes[0][0], ids, sweep["control_effort"], sweep["objective"], EFFORT_LABEL,
            objective, best_id)
    if timed:
        scatter(axes[0][1], ids, sweep["solve_ms_p99"], sweep["objective"],
                "solve time p99 [ms]", objective, best_id)
    failed = int(np.sum(~np.isfinite(sweep["objective"])))
    title = "follow_tune: %d settings, best id %d (lowest objective)" % (len(sweep), best_id)
    if failed:
        title += "; %d with a failed run not shown" % failed
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "pareto.png"), dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    main(sys.argv)
