#!/usr/bin/python3
"""Height and drift estimation in the loop, over the shipped walking scenarios, from one command.

Writes one variant file per (controller, person height, estimation on/off) and per
(controller, drift feed-forward on/off) under OUT/variants, runs them all with one follow_compare
call, and tabulates OUT/compare/runs/*/*/seed*/summary.json into OUT/estimation_report.md:

  * height: for each scenario, controller and true height, the height the controller applied at
    the end (mean and worst over seeds), the raw estimate, from when the applied height stays
    within 5 % (worst seed), when the estimator was first confident, the fraction of steps after
    that whose error is below 2 reported std (worst seed), and RMS e_h / visible fraction with the
    fixed 1.8 m against the estimated height;
  * drift: visible fraction and RMS e_u of each controller without and with drift feed-forward
    (scenario's own person);
  * lag (heights other than 1.7 m): RMS e_h and visible fraction with the fixed 1.8 m, the
    estimated height, the true height given to the controller from the start (the oracle: what
    height estimation can reach at best) and the estimated height with drift feed-forward.

--set KEY=VALUE (repeatable) is passed to every run, e.g. a rig whose camera is pitched against
its encoder and the tilt zero calibrate_tilt found for it. --reuse DIR takes the runs of an earlier estimation_eval folder where it has them all (same
binaries assumed), so a table can be added without rerunning the others.

Usage (from the repository root, after building follow_sim and follow_compare):
  scripts/estimation_eval.py --out /tmp/estimation-eval --jobs 2
Runs are deterministic; --seeds picks the seeds (the ideal-sensor scenarios give the same run
for every seed).
"""
import argparse
import json
import math
import os
import subprocess
import sys

SCENARIOS = ["line", "paper-circle", "figure-eight", "stop-and-go", "random-walk", "indoor",
             "outdoor"]


def write_variant(folder, label, controller, settings):
    path = os.path.join(folder, label + ".yaml")
    with open(path, "w") as f:
        f.write(f"controller: {controller}\nlabel: {label}\n")
        f.write("set:\n" if settings else "set: {}\n")
        for key, value in settings.items():
            f.write(f"  {key}: {value}\n")
    return path


def height_label(controller, kind, height_m):
    """kind: fixed (the assumed 1.8 m), est (estimated), oracle (told the truth), full (est + drift)."""
    return f"{controller}-{kind}-h{height_m}"


REUSE = []  # earlier estimation_eval folders (--reuse), searched after OUT


def summary_path(root, scenario, label, seed):
    return os.path.join(root, "compare", "runs", scenario, label, f"seed{seed}", "summary.json")


def load(out, scenario, label, seeds):
    runs = []
    for seed in seeds:
        found = [summary_path(r, scenario, label, seed) for r in [out] + REUSE]
        found = [p for p in found if os.path.exists(p)]
        if found:
            with open(found[0]) as f:
                runs.append(json.load(f))
        else:
            runs.append(None)  # a failed run: reported as such
    return runs


def reusable(label, seeds):
    return any(all(os.path.exists(summary_path(r, sc, label, seed))
                   for sc in SCENARIOS for seed in seeds) for r in REUSE)


def fmt(x, digits=3):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def values(runs, key, metric=False):
    out = []
    for r in runs:
        if r is None:
            out.append(None)
            continue
        v = r["metrics"].get(key) if metric else r.get(key)
        out.append(v)
    return out


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def worst(xs, larger_is_worse=True):
    # None (never within 5 %, never confident) is the worst there is.
    if any(x is None for x in xs):
        return None
    return max(xs) if larger_is_worse else min(xs)


def height_table(out, controllers, heights, seeds):
    lines = ["| scenario | controller | truth [m] | applied end (worst) [m] | raw end [m] | "
             "within 5 % from (worst) [s] | confident at [s] | covered (worst) | "
             "RMS e_h fixed / est [px] | visible fixed / est |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    failures = []
    for scenario in SCENARIOS:
        for c in controllers:
            for h in heights:
                est = load(out, scenario, height_label(c, "est", h), seeds)
                fixed = load(out, scenario, height_label(c, "fixed", h), seeds)
                if any(r is None for r in est + fixed):
                    lines.append(f"| {scenario} | {c} | {h} | run failed | | | | | | |")
                    failures.append((scenario, c, h, "run failed"))
                    continue
                applied = values(est, "person_height_applied_m")
                worst_applied = max(applied, key=lambda a: abs(a - h))
                within = values(est, "person_height_within_5pct_s")
                within_worst = worst(within)
                confident = values(est, "person_height_confident_s")
                covered = values(est, "person_height_covered_fraction")
                covered_worst = None if all(x is None for x in covered) else min(
                    x for x in covered if x is not None)
                eh_fixed = mean(values(fixed, "rms_e_h_px", metric=True))
                eh_est = mean(values(est, "rms_e_h_px", metric=True))
                vis_fixed = mean(values(fixed, "visible_fraction", metric=True))
                vis_est = mean(values(est, "visible_fraction", metric=True))
                lines.append(
                    f"| {scenario} | {c} | {h} | {fmt(mean(applied))} ({fmt(worst_applied)}) | "
                    f"{fmt(mean(values(est, 'person_height_raw_estimate_m')))} | "
                    f"{fmt(within_worst, 2) if within_worst is not None else 'never'} | "
                    f"{fmt(worst(confident), 2) if worst(confident) is not None else '-'} | "
                    f"{fmt(covered_worst, 2)} | {fmt(eh_fixed, 1)} / {fmt(eh_est, 1)} | "
                    f"{fmt(vis_fixed, 3)} / {fmt(vis_est, 3)} |")
                if within_worst is None or within_worst > 10.0:
                    failures.append((scenario, c, h, "not within 5 % by 10 s"))
                if covered_worst is not None and covered_worst < 0.9:
                    failures.append((scenario, c, h, f"covered {covered_worst:.2f} < 0.9"))
                if h != 1.7 and eh_est is not None and eh_fixed is not None and eh_est >= eh_fixed:
                    failures.append((scenario, c, h, "RMS e_h not better than fixed 1.8 m"))
                if vis_est is not None and vis_fixed is not None and vis_est < vis_fixed - 1e-9:
                    failures.append((scenario, c, h, "visible fraction lost"))
    return lines, failures


def lag_table(out, controllers, heights, seeds):
    lines = ["| scenario | controller | truth [m] | RMS e_h fixed 1.8 m / est / oracle / est + drift "
             "[px] | visible fixed / est / est + drift |", "|---|---|---|---|---|"]
    failures = []
    for scenario in SCENARIOS:
        for c in controllers:
            for h in heights:
                runs = {k: load(out, scenario, height_label(c, k, h), seeds)
                        for k in ("fixed", "est", "oracle", "full")}
                if any(r is None for rs in runs.values() for r in rs):
                    lines.append(f"| {scenario} | {c} | {h} | run failed | |")
                    failures.append((scenario, c, h, "run failed"))
                    continue
                eh = {k: mean(values(rs, "rms_e_h_px", metric=True)) for k, rs in runs.items()}
                vis = {k: mean(values(rs, "visible_fraction", metric=True))
                       for k, rs in runs.items()}
                lines.append(
                    f"| {scenario} | {c} | {h} | " +
                    " / ".join(fmt(eh[k], 1) for k in ("fixed", "est", "oracle", "full")) + " | " +
                    " / ".join(fmt(vis[k], 3) for k in ("fixed", "est", "full")) + " |")
                # Height alone is checked by the height table.
                if eh["full"] is not None and eh["fixed"] is not None and eh["full"] >= eh["fixed"]:
                    failures.append((scenario, c, h, "height + drift: RMS e_h not below fixed 1.8 m"))
                if vis["full"] is not None and vis["fixed"] is not None and (
                        vis["full"] < vis["fixed"] - 1e-9):
                    failures.append((scenario, c, h, "height + drift: visible fraction lost"))
    return lines, failures


def drift_table(out, controllers, seeds):
    lines = ["| scenario | controller | visible plain / drift | RMS e_u plain / drift [px] | "
             "RMS e_h plain / drift [px] |", "|---|---|---|---|---|"]
    failures = []
    for scenario in SCENARIOS:
        for c in controllers:
            plain = load(out, scenario, f"{c}-plain", seeds)
            drift = load(out, scenario, f"{c}-drift", seeds)
            if any(r is None for r in plain + drift):
                lines.append(f"| {scenario} | {c} | run failed | | |")
                failures.append((scenario, c, "run failed"))
                continue
            cells = []
            for key in ("visible_fraction", "rms_e_u_px", "rms_e_h_px"):
                a = mean(values(plain, key, metric=True))
                b = mean(values(drift, key, metric=True))
                cells.append(f"{fmt(a, 3 if key == 'visible_fraction' else 1)} / "
                             f"{fmt(b, 3 if key == 'visible_fraction' else 1)}")
            lines.append(f"| {scenario} | {c} | " + " | ".join(cells) + " |")
            vis_plain = values(plain, "visible_fraction", metric=True)
            vis_drift = values(drift, "visible_fraction", metric=True)
            if any(d < p - 1e-9 for p, d in zip(vis_plain, vis_drift)):
                failures.append((scenario, c, "drift lowers the visible fraction"))
    return lines, failures


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, help="output folder (must not exist)")
    parser.add_argument("--bin", default="build/bin", help="folder with follow_compare")
    parser.add_argument("--controllers", default="servo,mpc-ipopt,mpc-ceres")
    parser.add_argument("--heights", default="1.5,1.7,1.9")
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--jobs", default="2")
    parser.add_argument("--tables", default="height,drift,lag",
                        help="which tables (and so which runs): height, drift, lag")
    parser.add_argument("--no-drift", action="store_true", help="the same as --tables height")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override for every run, e.g. a calibrated rig: "
                        "world.tilt_zero_error_rad=0.01 controller.estimation.tilt_zero_rad=0.0104")
    parser.add_argument("--reuse", action="append", default=[],
                        help="earlier estimation_eval folder whose runs are taken where complete (run with the same --set)")
    args = parser.parse_args()
    tables = {"height"} if args.no_drift else set(args.tables.split(","))
    if not tables <= {"height", "drift", "lag"}:
        sys.exit(f"estimation_eval: --tables takes height, drift, lag; got {args.tables}")
    SCENARIOS[:] = args.scenarios.split(",")
    if os.path.exists(args.out):
        sys.exit(f"estimation_eval: {args.out} exists; give a new folder")
    REUSE[:] = args.reuse
    controllers = args.controllers.split(",")
    heights = [float(h) for h in args.heights.split(",")]
    lag_heights = [h for h in heights if h != 1.7]
    seeds = [int(s) for s in args.seeds.split(",")]
    folder = os.path.join(args.out, "variants")
    os.makedirs(folder)
    wanted = {}  # label -> (controller, settings)
    for c in controllers:
        for h in heights:
            kinds = (["fixed", "est"] if "height" in tables else []) + (
                ["fixed", "est", "oracle", "full"] if "lag" in tables and h in lag_heights else [])
            settings = {"fixed": {}, "est": {"controller.estimation.height": "true"},
                        "oracle": {"controller.assumed_person_height_m": h},
                        "full": {"controller.estimation.height": "true",
                                 "controller.estimation.drift_feedforward": "true"}}
            for k in kinds:
                wanted[height_label(c, k, h)] = (c, {"person.height_m": h, **settings[k]})
        if "drift" in tables:
            wanted[f"{c}-plain"] = (c, {})
            wanted[f"{c}-drift"] = (c, {"controller.estimation.drift_feedforward": "true"})
    variants = [write_variant(folder, label, c, settings)
                for label, (c, settings) in wanted.items() if not reusable(label, seeds)]
    cmd = [os.path.join(args.bin, "follow_compare"), "--controllers", "", "--scenarios",
           ",".join(SCENARIOS), "--seeds", args.seeds, "--jobs", args.jobs, "--out",
           os.path.join(args.out, "compare"), "--no-plots", "--no-progress"]
    for v in variants:
        cmd += ["--variant", v]
    for o in args.set:
        cmd += ["--set", o]
    if variants:
        print(" ".join(cmd), flush=True)
        rc = subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode
        if rc not in (0, 2):  # 2: some runs failed, reported below
            sys.exit(f"estimation_eval: follow_compare failed ({rc})")
    report = [f"# Estimation in the loop\n\nseeds {args.seeds}; `applied`: the height behind the "
              "controller's lambdas (1.8 m until the estimator is confident).\n"]
    if args.set:
        report.append("Every run with --set " + " ".join(args.set) + ".\n")
    failures = []
    if "height" in tables:
        h_lines, h_fail = height_table(args.out, controllers, heights, seeds)
        report += h_lines
        failures += [" / ".join(str(x) for x in f) for f in h_fail]
    if "drift" in tables:
        d_lines, d_fail = drift_table(args.out, controllers, seeds)
        report += ["\n## Drift feed-forward\n", *d_lines]
        failures += [" / ".join(str(x) for x in f) for f in d_fail]
    if "lag" in tables and lag_heights:
        l_lines, l_fail = lag_table(args.out, controllers, lag_heights, seeds)
        report += ["\n## RMS e_h: what the right height buys\n",
                   "oracle: the controller told the true height from the start, no estimation.\n",
                   *l_lines]
        failures += [" / ".join(str(x) for x in f) for f in l_fail]
    report += ["\n## Targets missed\n"] + [f"- {f}" for f in failures] + (
        ["- none"] if not failures else [])
    text = "\n".join(report) + "\n"
    with open(os.path.join(args.out, "estimation_report.md"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    main()
