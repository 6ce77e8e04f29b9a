"""The plotting helper every Foresight plot script imports (plot_eval.py, plot_coverage.py,
plot_timeline.py), so that the figures share one backend, one axis style and one way of saving.

Uses only python3 and Debian's python3-matplotlib; the Agg backend, because the scripts run
headless (from `foresight eval` / `foresight run` or by hand).
"""
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (re-exported: `from foresight_plot import plt`)

DPI = 120


def label(ax, xlabel, ylabel, title=None, **legend):
    """Axis labels, a light grid and, if anything is labelled, the legend (legend: keyword
    arguments of ax.legend)."""
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**legend)


def start_at_zero(ax, axis="y", top_at_least=1.0):
    """For a quantity that cannot be negative (a count, a time, cycles): the axis from 0, and to
    at least top_at_least, so that all-zero data sits on a 0..1 axis instead of one matplotlib
    centres on 0 (-0.05..0.05). Call after plotting; mark the points clip_on=False so that a
    marker at 0 shows whole."""
    top = max((ax.get_xlim() if axis == "x" else ax.get_ylim())[1], top_at_least)
    if axis == "x":
        ax.set_xlim(0, top)
    else:
        ax.set_ylim(0, top)


def save(fig, path, dpi=DPI, tight=True):
    """Saves fig to path as PNG and closes it. Written to a temporary name in the same folder and
    renamed, so a reader (a browser, the report) never sees half a file and a failed plot leaves
    no truncated PNG. The temporary name <name>.tmp.<pid> is one `foresight run` recognises as
    its own and cleans up if a killed script left it behind."""
    if tight:
        fig.tight_layout()
    tmp = f"{path}.tmp.{os.getpid()}"
    try:
        fig.savefig(tmp, dpi=dpi, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    print("wrote", path)
