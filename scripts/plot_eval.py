#!/usr/bin/python3
"""Plots of a `foresight eval` run from DIR/metrics.json into DIR/*.png.

P1: kde_nll.png (KDE NLL vs horizon, 16 and 14 joints), crps.png (CRPS vs horizon),
coverage.png (coverage at 50/80/95 % with the nominal lines), ade.png (best-of-K ADE/FDE of the
methods at 1 s and 2 s), skeletons.png (from DIR/skeleton_strip.json: ground truth solid and the
sampled futures translucent at 0.4 / 1 / 2 s, like the paper's sample figure). P2: mae.png (MAE
vs horizon, ours against the baselines and the published rows). p1g: p1g.png (root FDE, 95 %
sphere coverage and mean region radius against the horizon per method; all windows and the three
walking actions pooled). spheres: spheres.png (the simulation's joint spheres' coverage against the
horizon, before and after the sphere factors, and per joint group). Uses only python3 and Debian's python3-matplotlib.

Usage: /usr/bin/python3 scripts/plot_eval.py DIR
"""
import json
import os
import sys

from foresight_plot import label, plt, save

FPS = 25.0
STYLE = {
    "gp_coherent": dict(color="C0", ls="-"),
    "gp_independent": dict(color="C1", ls="--"),
    "gp_mean": dict(color="C4", ls=(0, (5, 1, 1, 1))),
    "zero_velocity": dict(color="C2", ls="-."),
    "constant_velocity": dict(color="C3", ls=":"),
}


def times(n):
    return [(k + 1) / FPS for k in range(n)]


def plot_p1(m, out):
    methods = [(n, m["methods"][n]) for n in m["method_order"]]
    windows = m["selection"]["num_windows"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for name, r in methods:
        nll = r["overall"].get("kde_nll")
        if not nll:
            continue
        axes[0].plot(times(len(nll["sum16"])), nll["sum16"], label=name, **STYLE.get(name, {}))
        axes[1].plot(times(len(nll["sum14"])), nll["sum14"], label=name, **STYLE.get(name, {}))
    axes[0].set_title("KDE NLL, 16 kept joints (hips degenerate)")
    axes[1].set_title("KDE NLL, 14 joints (without hips)")
    for ax in axes:
        label(ax, "horizon [s]", "NLL (sum over joints)")
    fig.suptitle(f"P1, {windows} windows")
    save(fig, os.path.join(out, "kde_nll.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, r in methods:
        crps = r["overall"].get("crps")
        if crps:
            ax.plot(times(len(crps["joints16"])), crps["joints16"], label=name + " (16)",
                    **STYLE.get(name, {}))
            if name == "gp_coherent":
                ax.plot(times(len(crps["joints32"])), crps["joints32"], color="C0", alpha=0.5,
                        label=name + " (32 zero-filled)")
    ax.axhline(0.021, color="k", lw=0.8, ls="--", label="paper mean 0.021")
    label(ax, "horizon [s]", "CRPS [m]", f"CRPS per coordinate, P1, {windows} windows", fontsize=8)
    save(fig, os.path.join(out, "crps.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    colors = {"50": "C0", "80": "C1", "95": "C2"}
    for name, r in methods:
        cov = r["overall"].get("coverage")
        if not cov:
            continue
        ls = "-" if name == "gp_coherent" else "--"
        for key, c in sorted(cov.items()):
            ax.plot(times(len(c["joints14"])), c["joints14"], color=colors.get(key, "k"), ls=ls,
                    label=f"{name} {key}%")
    for key in colors:
        ax.axhline(int(key) / 100.0, color=colors[key], lw=0.8, ls=":")
    ax.set_ylim(0, 1.02)
    label(ax, "horizon [s]", "empirical coverage (14 joints)",
          "Coverage of central intervals (dotted: nominal)", fontsize=7, ncol=2)
    save(fig, os.path.join(out, "coverage.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    kind = "upsampled" if m["configuration"].get("upsample", True) else "raw"
    labels, x = [], 0
    for name, r in methods:
        traj = r["overall"].get("trajectory", {})
        for i, (h, v) in enumerate(sorted(traj.items())):
            ax.bar(x + i * 0.4, v[kind]["ade"], width=0.38, color=f"C{i}",
                   label=f"ADE {h}" if x == 0 else None)
        labels.append(name)
        x += 1
    ax.set_xticks([i + 0.2 for i in range(len(labels))])
    ax.set_xticklabels(labels, rotation=15, fontsize=8)
    ax.set_ylabel("best-of-K ADE [m]")
    ax.set_title("ADE against the baselines")
    ax.legend()
    ax.grid(alpha=0.3, axis="y")
    save(fig, os.path.join(out, "ade.png"))


P1G_STYLE = {
    "zero_velocity": dict(color="C2", ls="-."),
    "constant_velocity": dict(color="C3", ls=":"),
    "learned_root": dict(color="C0", ls="-"),
    "learned_root_calibrated": dict(color="C4", ls="--"),
    "constant_velocity_calibrated": dict(color="C5", ls="--"),
}
WALKING = ["walking", "walkingdog", "walkingtogether"]


def pooled(r, actions):
    """Window-weighted mean curves of the actions present (None if none is)."""
    groups = [r["per_action"][a] for a in actions if a in r["per_action"]]
    if not groups:
        return None
    n = sum(g["num_windows"] for g in groups)
    keys = groups[0]["curves"].keys()
    return {k: [sum(g["num_windows"] * g["curves"][k][i] for g in groups) / n
                for i in range(len(groups[0]["curves"][k]))] for k in keys}, n


def plot_p1g(m, out):
    """p1g.png: root FDE, joint-sphere coverage and mean region radius against the horizon, per
    method; top row all windows, bottom row the three walking actions pooled."""
    methods = [(n, m["methods"][n]) for n in m["method_order"]]
    rows = [("all", {n: (r["overall"]["curves"], r["overall"]["num_windows"]) for n, r in methods})]
    walking = {n: pooled(r, WALKING) for n, r in methods}
    if all(v is not None for v in walking.values()):
        rows.append(("walking*", walking))
    fig, axes = plt.subplots(len(rows), 3, figsize=(13, 3.6 * len(rows)), squeeze=False)
    for row, (scope, curves) in enumerate(rows):
        ax_fde, ax_cov, ax_rad = axes[row]
        windows = next(iter(curves.values()))[1]
        for name, (c, _) in curves.items():
            style = P1G_STYLE.get(name, {})
            t = times(len(c["root_fde"]))
            ax_fde.plot(t, c["root_fde"], label=name, **style)
            ax_cov.plot(t, c["coverage95"], label=name + " (joints)", **style)
            if name != "zero_velocity":
                ax_cov.plot(t, c["root_coverage95"], alpha=0.45, label=name + " (root)",
                            **dict(style, lw=1))
            ax_rad.plot(t, c["radius"], label=name + " (joints)", **style)
            if name != "zero_velocity":
                ax_rad.plot(t, c["root_radius"], alpha=0.45, label=name + " (root)",
                            **dict(style, lw=1))
        ax_cov.axhline(0.95, color="k", lw=0.8, ls=":")
        ax_cov.set_ylim(0, 1.02)
        label(ax_fde, "horizon [s]", "root FDE [m] (horizontal)",
              f"Root error, {scope} ({windows} windows)", fontsize=7)
        label(ax_cov, "horizon [s]", "fraction inside the 95 % sphere",
              "Coverage of the regions (dotted: 0.95)", fontsize=6)
        label(ax_rad, "horizon [s]", "mean region radius [m]", "Region radius", fontsize=6)
    fig.suptitle("p1g: P1 windows with the root motion kept, in the frame of the last observed "
                 "root pose (walking* = walking, walkingdog, walkingtogether pooled)", fontsize=10)
    save(fig, os.path.join(out, "p1g.png"))


def plot_spheres(m, out):
    """spheres.png: the joint spheres' coverage against the horizon, before and after the sphere
    factors with the root applied and frozen (left), and per joint group, calibrated, frozen root
    (right); the grey band is the 93-97 % target."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    styles = {"raw": dict(ls="--", alpha=0.8), "calibrated": dict(ls="-")}
    for scope, color in [("root_applied", "C0"), ("frozen_root", "C3")]:
        for kind, style in styles.items():
            v = m[scope][kind]
            axes[0].plot(times(len(v)), v, color=color,
                         label=f"{scope.replace('_', ' ')}, "
                               f"{'no sphere factors' if kind == 'raw' else 'calibrated'}",
                         **style)
    for i, (name, g) in enumerate(m["by_joint_group"].items()):
        v = g["frozen_root"]
        if all(x is None for x in v):
            continue  # fixed by the skeleton in the root's frame (the hips): nothing to cover
        axes[1].plot(times(len(v)), [float("nan") if x is None else x for x in v],
                     color=f"C{i}", label=name)
    for ax in axes:
        ax.axhspan(0.93, 0.97, color="0.88", zorder=0)
        ax.axhline(0.95, color="k", lw=0.8, ls=":")
    windows = m["selection"]["num_windows"]
    label(axes[0], "horizon [s]", "fraction of true joints inside the sphere",
          f"Joint spheres (2.80 sigma_max), {windows} windows of S9 and S11", fontsize=7)
    label(axes[1], "horizon [s]", "fraction inside", "Per joint group, calibrated, frozen root",
          fontsize=7)
    save(fig, os.path.join(out, "spheres.png"))


def plot_p2(m, out):
    fig, ax = plt.subplots(figsize=(6, 4))
    for name in m["method_order"]:
        curve = m["methods"][name]["overall"]["curve"]
        ax.plot([40 * (k + 1) for k in range(len(curve))], curve, label=name,
                **STYLE.get(name, {}))
    ms = m["report_ms"]
    for (name, row), c in zip(m["published"].items(), ["C2", "C5", "C6"]):
        ax.plot(ms, row, "o", color=c, mfc="none", label=f"{name} (published, 15 actions)")
    label(ax, "horizon [ms]", "MAE [rad]", f"P2 MAE, mean of {len(m['selection']['actions'])} actions",
          fontsize=7)
    save(fig, os.path.join(out, "mae.png"))


# Parents of the 32 H3.6M joints (predictor/src/motion/skeleton.cc).
H36M_PARENT = [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22,
               12, 24, 25, 26, 27, 28, 27, 30]


def skeleton_bones(joints):
    """Bones between the kept joints (indices into `joints`; -1 = the root at the origin)."""
    index = {j: i for i, j in enumerate(joints)}
    bones = []
    for i, j in enumerate(joints):
        p = H36M_PARENT[j]
        while p > 0 and p not in index:
            p = H36M_PARENT[p]
        bones.append((index.get(p, -1) if p > 0 else -1, i))
    return bones


def plot_skeletons(strip, path):
    """Side view (forward = the main horizontal direction of the feet's motion, +y up)."""
    import numpy as np

    joints = strip["joints"]
    truth = np.array([s["truth"] for s in strip["steps"]])  # F x J x 3
    samples = np.array(strip["samples"])  # N x F x J x 3
    feet = [i for i, n in enumerate(strip["joint_names"]) if "Foot" in n or "Toe" in n]
    horizontal = truth[:, feet][:, :, [0, 2]].reshape(-1, 2)
    horizontal = horizontal - horizontal.mean(axis=0)
    forward = np.linalg.svd(horizontal, full_matrices=False)[2][0]

    def project(p):  # (..., 3) -> (..., 2): forward, up
        return np.stack([p[..., 0] * forward[0] + p[..., 2] * forward[1], p[..., 1]], axis=-1)

    bones = skeleton_bones(joints)
    fps = strip["fps"]
    seq = strip["sequence"]
    horizons = [0.4, 1.0, 2.0]
    fig, axes = plt.subplots(1, len(horizons), figsize=(3.2 * len(horizons), 4.0), sharey=True)
    for ax, h in zip(axes, horizons):
        k = int(round(h * fps))
        for n in range(samples.shape[0]):
            q = project(samples[n, k - 1])
            for a, b in bones:
                pa = q[a] if a >= 0 else np.zeros(2)
                ax.plot([pa[0], q[b][0]], [pa[1], q[b][1]], color="C0", alpha=0.08, lw=1)
        q = project(truth[k - 1])
        for a, b in bones:
            pa = q[a] if a >= 0 else np.zeros(2)
            ax.plot([pa[0], q[b][0]], [pa[1], q[b][1]], color="k", lw=2)
        ax.set_title(f"{h:.1f} s")
        ax.set_aspect("equal")
        ax.set_xlim(-0.9, 0.9)
        ax.set_xlabel("forward [m]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("up [m] (root frame)")
    fig.suptitle(f"{seq['subject']} {seq['action']} {seq['subaction']}, frame {strip['frame']}: "
                 f"truth (black) and {samples.shape[0]} {strip['sampling']} samples (blue)",
                 fontsize=9)
    save(fig, path)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    out = sys.argv[1]
    with open(os.path.join(out, "metrics.json")) as f:
        m = json.load(f)
    if m["configuration"]["protocol"] == "p1g":
        plot_p1g(m, out)
    elif m["configuration"]["protocol"] == "spheres":
        plot_spheres(m, out)
    elif m["configuration"]["protocol"] == "p1":
        plot_p1(m, out)
        strip = os.path.join(out, "skeleton_strip.json")
        if os.path.exists(strip):
            with open(strip) as f:
                plot_skeletons(json.load(f), os.path.join(out, "skeletons.png"))
    else:
        plot_p2(m, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
