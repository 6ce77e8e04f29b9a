#!/usr/bin/python3
"""Per-step interval coverage of P1 evaluations side by side (issue 10: before and after the
per-step calibration).

  scripts/plot_coverage.py OUT.png LABEL=runs/eval_a/metrics.json LABEL=runs/eval_b/metrics.json

Each metrics.json is `foresight eval --protocol p1`'s; the GP's coherent sampler, 14 moving joints,
per-coordinate central intervals of 50, 80 and 95 %, against the horizon.
"""
import json
import sys

from foresight_plot import plt, save


def main(argv):
    if len(argv) < 3 or any("=" not in a for a in argv[2:]):
        sys.exit(__doc__)
    out = argv[1]
    runs = []
    for arg in argv[2:]:
        label, path = arg.split("=", 1)
        try:
            with open(path) as f:
                metrics = json.load(f)
            coverage = metrics["methods"]["gp_coherent"]["overall"]["coverage"]
        except (OSError, KeyError, json.JSONDecodeError) as e:
            sys.exit(f"error: {path}: not a P1 metrics.json ({e})")
        runs.append((label, coverage))
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=False)
    for ax, level in zip(axes, ["50", "80", "95"]):
        nominal = int(level) / 100.0
        for label, coverage in runs:
            values = coverage[level]["joints14"]
            t = [(k + 1) / 25.0 for k in range(len(values))]
            ax.plot(t, values, label=label)
        band = 0.02 if level == "95" else 0.05
        ax.axhspan(nominal - band, nominal + band, color="0.85", zorder=0,
                   label=f"target {level} ± {int(100 * band)} points")
        ax.axhline(nominal, color="k", lw=0.8)
        ax.set_title(f"{level} % interval")
        ax.set_xlabel("horizon [s]")
        ax.set_ylim(max(0.0, nominal - 0.2), 1.0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("coverage (14 joints, per coordinate)")
    axes[0].legend(fontsize=8, loc="upper right")
    fig.suptitle("P1 test windows (S9, S11): coverage per step")
    save(fig, out, dpi=110)


if __name__ == "__main__":
    main(sys.argv)
