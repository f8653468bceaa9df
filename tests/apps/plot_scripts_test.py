#!/usr/bin/env python3
"""The plot scripts on tiny inputs: a real short follow_sim run, a compare folder and a sweep.

Usage: plot_scripts_test.py BIN_DIR   (holds follow_sim and the plot scripts)

Checks what the plots are drawn from, not only that files appear: the shaded states (out of
image, hidden, no box while visible), the true h masked while the person is out of the image,
the image borders on the error panel, the limits on the angle panel, bystanders and occluders on
paths.png, the per-seed band of the overlay and the best setting of the Pareto plot.
"""
import csv
import os
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

BIN = os.path.abspath(sys.argv[1])
sys.path.insert(0, BIN)
import plot_compare  # noqa: E402
import plot_follow  # noqa: E402
import plot_tune  # noqa: E402

failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print("FAIL: " + what, file=sys.stderr)


def nonempty(path):
    return os.path.isfile(path) and os.path.getsize(path) > 1000


def follow_sim(out, *args):
    subprocess.run([os.path.join(BIN, "follow_sim"), "--no-plots", "--out", out] + list(args),
                   check=True, stdout=subprocess.DEVNULL)


def test_follow(tmp):
    run = os.path.join(tmp, "occ")
    # A bystander, an occlusion window and a crate, 4 s.
    follow_sim(run, "--scenario", "occlusion", "--duration", "4",
               "--set", "sensor.occlusions_s=[[1.0, 2.0]]",
               "--set", "world.occluders=[{center_m: [4, -3], size_m: [1, 1], height_m: 1}]")
    tr, summary = plot_follow.load(run)
    masks = plot_follow.states(tr)
    window = (tr["t"] >= 1.0) & (tr["t"] <= 2.0)
    check(masks["hidden"][window].all(), "the occlusion window is not shaded as hidden")
    check(not masks["hidden"][tr["t"] < 0.9].any(), "hidden shading before the window")
    check(not masks["out_of_image"].any(), "out of image shading while in the image")
    spans = plot_follow.spans(tr["t"], masks["hidden"], 0.025)
    check(len(spans) == 1 and abs(spans[0][0] - 1.0) < 1e-9 and abs(spans[0][1] - 2.025) < 1e-6,
          "hidden spans %s, expected [(1.0, 2.025)]" % spans)
    panels = {p[0]: p for p in plot_follow.figure5_panels(tr, summary)}
    border_values = sorted(v for v, _, _, _ in panels["fig5_errors"][3])
    check(border_values == [-320.0, -240.0, 240.0, 320.0],
          "image borders on the error panel: %s" % border_values)
    limit_values = sorted(v for v, _, _, _ in panels["fig5_pan_tilt_angles"][3])
    check(limit_values == [-2.6, -0.5, 1.0, 2.6], "joint limits drawn: %s" % limit_values)
    rate_labels = [label for _, label, _ in panels["fig5_pan_tilt_rates"][1]]
    check(any("omega_r" in label for label in rate_labels), "no omega_r on the rates panel")
    plot_follow.main(["plot_follow.py", run])
    for name in ("figure5", "fig5_pan_tilt_rates", "fig5_base_speed", "fig5_errors",
                 "fig5_half_height", "fig5_pan_tilt_angles", "paths"):
        check(nonempty(os.path.join(run, name + ".png")), "missing plot %s.png" % name)
    check("other0_x_m" in tr.dtype.names, "the trace carries no bystander")
    check(len(summary["world"]["occluders"]) == 1, "summary.json carries no occluder")


def test_half_height_masked(tmp):
    # Synthetic: the person goes out of the image at steps 3-5, where the true h is huge.
    n = 10
    names = ["t", "valid", "visible", "in_image", "h_px", "true_v_px", "true_v2_px", "true_u_px",
             "e_u_px", "e_v_px", "e_v2_px", "omega_alpha_radps", "omega_beta_radps",
             "omega_r_radps", "V_r_mps", "alpha_rad", "beta_rad"]
    rows = np.zeros((n, len(names)))
    rows[:, 0] = np.arange(n) * 0.025
    col = {k: i for i, k in enumerate(names)}
    rows[:, col["valid"]] = rows[:, col["visible"]] = rows[:, col["in_image"]] = 1
    rows[3:6, [col["valid"], col["visible"], col["in_image"]]] = 0
    rows[:, col["true_v_px"]] = 250.0
    rows[:, col["true_v2_px"]] = 150.0
    rows[3:6, col["true_v2_px"]] = -5000.0
    path = os.path.join(tmp, "synthetic.csv")
    np.savetxt(path, rows, delimiter=",", header=",".join(names), comments="")
    tr = np.genfromtxt(path, delimiter=",", names=True)
    summary = {"H_px": 100.0, "camera": {"cx": 320, "cy": 240, "width": 640, "height": 480}}
    panels = {p[0]: p for p in plot_follow.figure5_panels(tr, summary)}
    true_h = [values for values, label, _ in panels["fig5_half_height"][1] if "true" in label][0]
    check(np.isnan(true_h[3:6]).all(), "h (true) drawn while the person is out of the image")
    check(np.allclose(true_h[:3], 100.0), "h (true) missing while in the image")
    masks = plot_follow.states(tr)
    check(masks["out_of_image"][3:6].all() and not masks["out_of_image"][:3].any(),
          "out-of-image shading")


def test_compare(tmp):
    out = os.path.join(tmp, "cmp")
    os.makedirs(out)
    rows = []
    for controller in ("servo", "servo-K2"):
        for seed in (1, 2):
            run = os.path.join(out, "runs", "static", controller, "seed%d" % seed)
            extra = ["--set", "controller.servo.K2=2"] if controller == "servo-K2" else []
            follow_sim(run, "--scenario", "static", "--duration", "2", "--sensor", "noisy",
                       "--seed", str(seed), *extra)
            rows.append({"scenario": "static", "controller": controller, "seed": str(seed)})
    with open(os.path.join(out, "results.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["scenario", "controller", "seed"])
        writer.writeheader()
        writer.writerows(rows)
    picked = plot_compare.runs_by_scenario(out)
    check(picked == {"static": {"servo": ["1", "2"], "servo-K2": ["1", "2"]}},
          "every seed of every controller is drawn: %s" % picked)
    plot_compare.main(["plot_compare.py", out])
    check(nonempty(os.path.join(out, "static.png")), "missing static.png")


def test_tune(tmp):
    out = os.path.join(tmp, "tune")
    os.makedirs(out)
    header = ("id,controller.servo.K1,objective,rms_e_u_px,rms_e_v_px,rms_e_h_px,"
              "visible_fraction,limit_violations,control_effort,solve_ms_p99,failed_runs,"
              "spec_hash")
    lines = [header,
             "0,0.5,80,40,10,30,1,0,0.1,,0,abc",
             "1,1,60,30,10,20,1,0,0.2,,0,abc",
             "2,2,70,35,10,25,1,0,0.3,,0,abc",
             "3,4,,,,,,,,,1,abc"]
    with open(os.path.join(out, "sweep.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    x = np.array([0.1, 0.2, 0.3])
    y = np.array([80.0, 60.0, 70.0])
    check(list(plot_tune.pareto_mask(x, y)) == [True, True, False], "Pareto front")
    check("[px]" in plot_tune.objective_label("tracking_px"), "objective without units")
    plot_tune.main(["plot_tune.py", out, "tracking_px", "1"])
    check(nonempty(os.path.join(out, "pareto.png")), "missing pareto.png")


def main():
    with tempfile.TemporaryDirectory() as tmp:
        test_follow(tmp)
        test_half_height_masked(tmp)
        test_compare(tmp)
        test_tune(tmp)
    if failures:
        sys.exit("%d check(s) failed" % len(failures))
    print("plot scripts: all checks passed")


if __name__ == "__main__":
    main()
