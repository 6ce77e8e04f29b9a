#!/usr/bin/python3
"""Sampled futures of one joint under two models, against the truth: what a temporally
correlated noise changes (README, "The noise model").

usage: scripts/plot_noise_samples.py OUT.png [--subject S9 --action walking --sub 1 --frame 300]
                                      [--joint RightHand] [--axis 0] [--samples 20]
                                      [--models LABEL=FILE ...]

Needs the foresight Python module (built with the program: build/python) and Debian's
python3-matplotlib. Each model forecasts the same window; the plot shows --samples coherent
samples of the joint's coordinate (root frame, --axis 0 x, 1 y (up), 2 z) over the
2 s, the truth in black.
"""
import argparse
import os
import sys

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
try:
    import foresight
except ImportError:  # not on PYTHONPATH: the default build's module
    sys.path.insert(0, os.path.join(ROOT, "build", "python"))
    import foresight
from foresight_plot import label, plt, save  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--subject", default="S9")
    ap.add_argument("--action", default="walking")
    ap.add_argument("--sub", type=int, default=1)
    ap.add_argument("--frame", type=int, default=300, help="last observed 25 Hz frame")
    ap.add_argument("--joint", default="RightHand")
    ap.add_argument("--axis", type=int, default=0, choices=(0, 1, 2))
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--models", nargs="+", metavar="LABEL=FILE",
                    default=["paper parity (per-step noise)=" +
                             os.path.join(ROOT, "models", "p1_6d_paper.fsgp"),
                             "default (low-rank noise)=" +
                             os.path.join(ROOT, "models", "p1_6d.fsgp")])
    a = ap.parse_args()
    names = list(foresight.JOINT_NAMES)
    if a.joint not in names:
        sys.exit(f"error: --joint {a.joint} is not one of {', '.join(names)}")
    j = names.index(a.joint)
    motion = foresight.downsample_to_25hz(foresight.read_motion(a.subject, a.action, a.sub))
    H, F = 12, 50
    if a.frame - H + 1 < 0 or a.frame + F >= motion.shape[0]:
        sys.exit(f"error: --frame {a.frame} leaves no full window in {motion.shape[0]} frames")
    past = motion[a.frame - H + 1:a.frame + 1]
    truth = foresight.joint_positions(motion[a.frame:a.frame + F + 1])  # (F + 1, 32, 3) root frame
    t = [k / 25.0 for k in range(F + 1)]
    fig, axes = plt.subplots(1, len(a.models), figsize=(5.2 * len(a.models), 3.6), sharey=True)
    axes = axes if len(a.models) > 1 else [axes]
    for ax, spec in zip(axes, a.models):
        name, path = spec.split("=", 1)
        p = foresight.Predictor(path)
        s = p.sample_positions(p.forecast(past), a.samples, seed=a.seed)  # (N, F, 32, 3)
        for n in range(a.samples):
            ax.plot(t[1:], s[n, :, j, a.axis], color="tab:blue", alpha=0.45, lw=0.9)
        ax.plot(t, truth[:, j, a.axis], color="black", lw=2.0, label="truth")
        ylabel = f"{a.joint} {('x', 'y (up)', 'z')[a.axis]} in the root frame [m]"
        label(ax, "time ahead [s]", ylabel if ax is axes[0] else "", name, fontsize=8)
    fig.suptitle(f"{a.subject} {a.action} {a.sub}, frame {a.frame}: {a.samples} coherent samples",
                 fontsize=10)
    save(fig, a.out)


if __name__ == "__main__":
    main()
