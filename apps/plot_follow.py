#!/usr/bin/env python3
"""Plots one follow_sim run: the paper's Figure 5 panels and a top-down view of the paths.

Usage: plot_follow.py RUN_DIR   (RUN_DIR holds trace.csv and summary.json)

Writes figure5.png (every panel on one time axis), one PNG per panel (fig5_*.png, also on the
whole run's time axis) and paths.png. Time when the person is out of the image, hidden (in the
image but behind a wall or occluder, or in an occlusion window) or lost by the tracker while
visible is shaded on every time panel, from the trace's in_image, visible and valid columns.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches as mpatches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# Why the controller had no usable box, most serious first (sim/README.md, trace columns).
SHADES = [("out_of_image", "out of image", "#d62728", 0.16),
          ("hidden", "hidden (wall, occluder, occlusion)", "#ff7f0e", 0.20),
          ("lost", "no box while visible", "#7f7f7f", 0.22)]


def load(run_dir):
    trace = np.genfromtxt(os.path.join(run_dir, "trace.csv"), delimiter=",", names=True)
    trace = np.atleast_1d(trace)
    with open(os.path.join(run_dir, "summary.json")) as f:
        summary = json.load(f)
    return trace, summary


def column(tr, name, default=np.nan):
    if name in tr.dtype.names:
        return tr[name]
    return np.full(len(tr), default, dtype=float)


def camera_of(summary):
    """(cx, cy, width, height) in px, with or without units in the key names."""
    cam = summary["camera"]

    def get(*keys):
        for k in keys:
            if k in cam:
                return float(cam[k])
        raise KeyError(keys[0])

    return (get("cx_px", "cx"), get("cy_px", "cy"), get("width_px", "width"),
            get("height_px", "height"))


def states(tr):
    """Boolean masks per step: out of image, hidden, lost while visible."""
    valid = column(tr, "valid", 1) > 0.5
    visible = column(tr, "visible", 1) > 0.5
    in_image = column(tr, "in_image", np.nan)
    in_image = np.where(np.isnan(in_image), visible, in_image > 0.5).astype(bool)
    return {"out_of_image": ~in_image, "hidden": in_image & ~visible, "lost": visible & ~valid}


def spans(t, mask, dt):
    """[t0, t1) intervals where mask holds; a step covers one control period."""
    out = []
    start = None
    for k, m in enumerate(mask):
        if m and start is None:
            start = t[k]
        if not m and start is not None:
            out.append((start, t[k]))
            start = None
    if start is not None:
        out.append((start, t[-1] + dt))
    return out


def shade(ax, t, masks, dt):
    for key, _, colour, alpha in SHADES:
        for t0, t1 in spans(t, masks[key], dt):
            ax.axvspan(t0, t1, color=colour, alpha=alpha, linewidth=0, zorder=0)


def shade_legend_handles(masks):
    return [mpatches.Patch(color=c, alpha=min(1.0, 2.5 * a), label=label)
            for key, label, c, a in SHADES if masks[key].any()]


def figure5_panels(tr, summary):
    """[(file name, [(values, label, style)], ylabel, horizontal lines)], in figure order."""
    H = summary["H_px"]
    cx, cy, width, height = camera_of(summary)
    in_image = states(tr)["out_of_image"] == 0
    true_h = np.where(in_image, tr["true_v_px"] - tr["true_v2_px"], np.nan)
    true_e_u = np.where(in_image, tr["true_u_px"] - cx, np.nan)
    true_e_v = np.where(in_image, tr["true_v_px"] - cy, np.nan)
    limits = summary.get("limits", {})
    border = "#444444"
    angle_lines = []
    for key, label, colour in (("pan_min_rad", "pan limits", "C0"), ("pan_max_rad", None, "C0"),
                               ("tilt_min_rad", "tilt limits", "C1"),
                               ("tilt_max_rad", None, "C1")):
        if key in limits:
            angle_lines.append((limits[key], label, colour))
    return [
        ("fig5_pan_tilt_rates",
         [(tr["omega_alpha_radps"], "omega_alpha (pan)", {}),
          (tr["omega_beta_radps"], "omega_beta (tilt)", {}),
          (tr["omega_r_radps"], "omega_r (base yaw)", {"linestyle": "--"})],
         "rate [rad/s]", []),
        ("fig5_base_speed", [(tr["V_r_mps"], "V_r", {})], "V_r [m/s]", []),
        ("fig5_errors",
         [(tr["e_u_px"], "e_u", {"color": "C0"}), (tr["e_v_px"], "e_v", {"color": "C1"}),
          (tr["e_v2_px"], "e_v2", {"color": "C2"}),
          (true_e_u, "e_u true", {"color": "C0", "linewidth": 0.7, "linestyle": ":"}),
          (true_e_v, "e_v true", {"color": "C1", "linewidth": 0.7, "linestyle": ":"})],
         "image error [px]",
         [(-cx, "image border u", border, "--"), (width - cx, None, border, "--"),
          (-cy, "image border v", border, "-."), (height - cy, None, border, "-.")]),
        ("fig5_half_height",
         [(tr["h_px"], "h (measured)", {}), (true_h, "h (true, in image)", {}),
          (np.full(len(tr), H), "H", {"color": "k", "linewidth": 0.8})],
         "box height h [px]", []),
        ("fig5_pan_tilt_angles",
         [(tr["alpha_rad"], "alpha (pan)", {"color": "C0"}),
          (tr["beta_rad"], "beta (tilt)", {"color": "C1"})],
         "joint angle [rad]",
         [(value, label, colour, ":") for value, label, colour in angle_lines]),
    ]


def draw_panel(ax, tr, masks, dt, duration, panel):
    _, curves, ylabel, lines = panel
    t = tr["t"]
    shade(ax, t, masks, dt)
    for values, label, style in curves:
        style = dict(style)
        ax.plot(t, values, label=label, linewidth=style.pop("linewidth", 1.2), **style)
    for line in lines:
        value, label, colour, dash = line
        ax.axhline(value, color=colour, linestyle=dash, linewidth=0.9, label=label)
    ax.set_xlim(0.0, duration)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    handles, _ = ax.get_legend_handles_labels()
    if len(handles) > 1:
        ax.legend(loc="best", fontsize=7, ncol=2)


def title_of(summary):
    return "%s / %s / seed %s" % (summary["scenario"], summary["controller"], summary["seed"])


def run_span(tr, summary):
    """(control period, duration) so that every panel spans the whole run."""
    dt = 1.0 / float(summary.get("control_hz", 40.0))
    duration = float(summary.get("duration_s", tr["t"][-1] + dt))
    return dt, max(duration, tr["t"][-1] + dt)


def add_shade_legend(fig, masks):
    handles = shade_legend_handles(masks)
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8,
                   frameon=False)


def plot_figure5(tr, summary, out_dir):
    masks = states(tr)
    dt, duration = run_span(tr, summary)
    panels = figure5_panels(tr, summary)
    for panel in panels:
        fig, ax = plt.subplots(figsize=(7, 3.4))
        draw_panel(ax, tr, masks, dt, duration, panel)
        ax.set_xlabel("t [s]")
        ax.set_title(title_of(summary), fontsize=9)
        add_shade_legend(fig, masks)
        fig.tight_layout(rect=(0, 0.07 if masks_any(masks) else 0, 1, 1))
        fig.savefig(os.path.join(out_dir, panel[0] + ".png"), dpi=110)
        plt.close(fig)
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.2 * len(panels) + 0.8), sharex=True)
    for ax, panel in zip(axes, panels):
        draw_panel(ax, tr, masks, dt, duration, panel)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Figure 5 panels: " + title_of(summary), fontsize=10)
    add_shade_legend(fig, masks)
    fig.tight_layout(rect=(0, 0.03 if masks_any(masks) else 0, 1, 1))
    fig.savefig(os.path.join(out_dir, "figure5.png"), dpi=110)
    plt.close(fig)


def masks_any(masks):
    return any(m.any() for m in masks.values())


def draw_box(ax, centre, size, yaw, **style):
    c, s = np.cos(yaw), np.sin(yaw)
    hx, hy = 0.5 * size[0], 0.5 * size[1]
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    world = corners @ np.array([[c, s], [-s, c]]) + np.asarray(centre)
    ax.add_patch(mpatches.Polygon(world, closed=True, **style))


def plot_paths(tr, summary, out_dir):
    fig, ax = plt.subplots(figsize=(7, 7))
    world = summary.get("world", {})
    room = world.get("room")
    if room:
        draw_box(ax, room["center_m"], room["size_m"], 0.0, fill=False, edgecolor="#555555",
                 linewidth=2.0, label="room walls")
    for k, o in enumerate(world.get("occluders", [])):
        rgb = np.asarray(o.get("color_rgb", [140, 90, 60])) / 255.0
        draw_box(ax, o["center_m"], o["size_m"], o.get("yaw_rad", 0.0), facecolor=rgb,
                 edgecolor="k", alpha=0.8, label="occluder" if k == 0 else None)
    rx, ry = tr["robot_x_m"], tr["robot_y_m"]
    hx, hy = tr["human_x_m"], tr["human_y_m"]
    ax.plot(rx, ry, color="C0", label="robot", linewidth=1.5, zorder=3)
    ax.plot(hx, hy, color="C1", label="person", linewidth=1.5, zorder=3)
    unseen = ~(column(tr, "visible", 1) > 0.5)
    if unseen.any():
        ax.plot(np.where(unseen, hx, np.nan), np.where(unseen, hy, np.nan), color="#d62728",
                linewidth=3.0, alpha=0.5, label="person not visible", zorder=2)
    k = 0
    while "other%d_x_m" % k in tr.dtype.names:
        ox, oy = tr["other%d_x_m" % k], tr["other%d_y_m" % k]
        ax.plot(ox, oy, color="C4", linewidth=1.2, label="bystanders" if k == 0 else None)
        ax.plot(ox[0], oy[0], "s", color="C4", markersize=6)
        k += 1
    ax.plot(rx[0], ry[0], "o", color="C0", label="robot start")
    ax.plot(hx[0], hy[0], "o", color="C1", label="person start")
    ax.plot(rx[-1], ry[-1], "x", color="C0", markersize=8, mew=2, label="robot end")
    ax.plot(hx[-1], hy[-1], "x", color="C1", markersize=8, mew=2, label="person end")
    # Camera viewing direction every ~2 s.
    step = max(1, int(round(2.0 * summary["control_hz"])))
    psi = tr["robot_theta_rad"][::step] + tr["alpha_rad"][::step]
    ax.quiver(rx[::step], ry[::step], np.cos(psi), np.sin(psi), color="C2", angles="xy",
              scale_units="inches", scale=2.5, width=0.004, label="camera heading", zorder=4)
    # Everyone's whole path (and the room, when it is not far bigger) fits the view.
    xs = np.concatenate([rx, hx] + [tr["other%d_x_m" % i] for i in range(k)])
    ys = np.concatenate([ry, hy] + [tr["other%d_y_m" % i] for i in range(k)])
    xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
    lo = np.array([xs.min(), ys.min()])
    hi = np.array([xs.max(), ys.max()])
    if room:
        c, s = np.asarray(room["center_m"]), 0.5 * np.asarray(room["size_m"])
        if np.all(2.0 * s <= 2.0 * np.maximum(hi - lo, 1.0) + 6.0):
            lo, hi = np.minimum(lo, c - s), np.maximum(hi, c + s)
    pad = 0.08 * max(hi - lo) + 0.3
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    ax.set_title("paths: " + title_of(summary), fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "paths.png"), dpi=110)
    plt.close(fig)


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    run_dir = argv[1]
    tr, summary = load(run_dir)
    plot_figure5(tr, summary, run_dir)
    plot_paths(tr, summary, run_dir)


if __name__ == "__main__":
    main(sys.argv)
