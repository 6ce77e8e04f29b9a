#!/usr/bin/python3
"""sweep.png from DIR/sweep.csv (foresight sweep): per controller, safety against productivity.

Left: hindsight-unsafe time and ISO violation time while moving (mean per run, 95 % bootstrap
interval) against the mean task cycles per run; right: contacts (total) against the mean
slowdown. One marker per controller; only complete runs count.
"""
import csv
import random
import sys
from pathlib import Path

import foresight_plot as fp
from foresight_plot import plt

COLOURS = {"none": "#888888", "reactive": "#1f77b4", "constant_velocity": "#ff7f0e",
           "gp": "#2ca02c", "oracle": "#9467bd"}


def number(text):
    try:
        return float(text)
    except ValueError:
        return None


def mean_interval(values, resamples=2000, seed=0):
    values = [v for v in values if v is not None]
    if not values:
        return None
    rng = random.Random(seed)
    means = sorted(sum(rng.choice(values) for _ in values) / len(values)
                   for _ in range(resamples))
    mean = sum(values) / len(values)
    return mean, means[int(0.025 * (resamples - 1))], means[int(0.975 * (resamples - 1))]


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: plot_sweep.py SWEEP_DIR")
    out = Path(sys.argv[1])
    path = out / "sweep.csv"
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if r.get("state") == "complete"]
    except OSError as e:
        print(f"{path}: {e.strerror}", file=sys.stderr)
        sys.exit(2)
    controllers = []
    for r in rows:
        if r["controller"] not in controllers:
            controllers.append(r["controller"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for c in controllers:
        mine = [r for r in rows if r["controller"] == c]
        colour = COLOURS.get(c, None)
        cycles = mean_interval([number(r["cycles"]) for r in mine])
        unsafe = mean_interval([number(r["t_unsafe"]) for r in mine])
        moving = mean_interval([number(r["t_violation_moving"]) for r in mine])
        slowdown = mean_interval([number(r["slowdown"]) for r in mine])
        contacts = sum(number(r["n_contact"]) or 0 for r in mine)
        if cycles and unsafe:
            ax = axes[0]
            ax.errorbar(cycles[0], unsafe[0], xerr=[[cycles[0] - cycles[1]], [cycles[2] - cycles[0]]],
                        yerr=[[unsafe[0] - unsafe[1]], [unsafe[2] - unsafe[0]]], fmt="o",
                        color=colour, capsize=3, clip_on=False, label=f"{c}: t_unsafe")
            if moving:
                ax.errorbar(cycles[0], moving[0], yerr=[[moving[0] - moving[1]], [moving[2] - moving[0]]],
                            fmt="s", mfc="none", color=colour, capsize=3, clip_on=False,
                            label=f"{c}: t_violation_moving")
        if slowdown:
            axes[1].errorbar(slowdown[0], contacts,
                             xerr=[[slowdown[0] - slowdown[1]], [slowdown[2] - slowdown[0]]],
                             fmt="o", color=colour, capsize=3, clip_on=False, label=c)
    # Cycles, times and contacts cannot be negative: those axes start at 0 (and reach at least 1,
    # also when every run has 0 of them); the slowdown axis is left to matplotlib.
    fp.start_at_zero(axes[0], "x")
    fp.start_at_zero(axes[0], "y")
    fp.start_at_zero(axes[1], "y")
    axes[1].yaxis.get_major_locator().set_params(integer=True)  # a count: whole ticks
    fp.label(axes[0], "task cycles per run [1] (more is better)",
             "time per run [s] (less is safer)", "safety against productivity", fontsize=7)
    fp.label(axes[1], "slowdown: t_task / t_task without the person [1] (less is better)",
             "robot-human contacts, total [1]", "contacts against slowdown", fontsize=7)
    fig.suptitle(f"{out.name}: {len(rows)} complete runs; means with 95 % bootstrap intervals",
                 fontsize=10)
    fp.save(fig, out / "sweep.png")


if __name__ == "__main__":
    main()
