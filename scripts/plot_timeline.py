#!/usr/bin/python3
"""The timeline of one `foresight run`: RUN_DIR/log.csv and RUN_DIR/summary.json into
RUN_DIR/timeline.png (written atomically), four or five panels over the run's time:

  (a) separation d and ISO's protective separation S_p, the steps with d < S_p shaded (red while
      the robot moves, orange while it is stopped: summary.json's t_violation_moving and
      t_intrusion_stopped; one colour for a log without the `moving` column)
  (b) alpha (applied) and, where the controller has them, alpha_guard and alpha_pred
  (c) the controller state as coloured bands, the protective stops (trigger, cause, resume), the
      reroute attempts and the contacts
  (d) the forecast: pred_d_min (the robot's distance to the predicted regions over the horizon)
      and the steps on the reactive fallback, with the whole run's coverage, region radius and
      MPJPE at 0.4 / 1 / 2 s (summary.json) as a table
  (e) with RUN_DIR/predictions.csv (runs with a forecaster): per forecast update, at the time it
      was made, the fraction of the joints its 0.4 / 1 / 2 s regions covered (mean over the last
      second of updates) and those regions' mean radius: where the forecast missed, and how wide
      it was when the robot acted on it

Uses only python3 and Debian's python3-matplotlib. Exit code 2 on a missing or malformed input.

Usage: /usr/bin/python3 scripts/plot_timeline.py RUN_DIR
"""
import csv
import json
import os
import sys

from foresight_plot import label, plt, save

# Fixed colours per state, so that every run's timeline reads the same way.
STATE_COLORS = {
    "NOMINAL": "#4caf50",
    "SCALED": "#ffc107",
    "REROUTING": "#2196f3",
    "PROTECTIVE_STOP": "#e53935",
    "HOLD": "#8e24aa",
}
# Legends beside the panels: inside, they would hide the curves and the stop labels.
OUTSIDE = dict(fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0), borderaxespad=0.0)
MOVING_COLOR = "#e53935"
STOPPED_COLOR = "#fb8c00"


def read_log(path):
    """The columns of log.csv as lists of strings, by header name."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or "t" not in rows[0]:
        raise ValueError("no header with a 't' column")
    header = rows[0]
    cols = {name: [] for name in header}
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"line {n}: {len(row)} fields, the header has {len(header)}")
        for name, value in zip(header, row):
            cols[name].append(value)
    return cols


def numbers(values):
    """Floats, NaN for the empty fields (a column without a value at that step)."""
    return [float(v) if v != "" else float("nan") for v in values]


def present(values):
    """True if any field of the column has a value."""
    return any(v != "" for v in values)


def intervals(t, mask, dt):
    """[start, end) of each run of consecutive steps where mask holds (each step lasts dt)."""
    out, start = [], None
    for ti, m in zip(t, mask):
        if m and start is None:
            start = ti
        elif not m and start is not None:
            out.append((start, ti))
            start = None
    if start is not None:
        out.append((start, t[-1] + dt))
    return out


def plot_separation(ax, t, cols, dt, summary):
    d = numbers(cols["d"])
    sp = numbers(cols["S_p"])
    ax.plot(t, d, color="C0", lw=1.4, label="d (separation)")
    ax.plot(t, sp, color="k", lw=1.0, ls="--", label="S_p (ISO protective separation)")
    violation = [a < b for a, b in zip(d, sp)]
    if "moving" in cols:
        moving = [m == "1" for m in cols["moving"]]
        groups = [("d < S_p, robot moving", MOVING_COLOR, [v and m for v, m in zip(violation, moving)]),
                  ("d < S_p, robot stopped", STOPPED_COLOR,
                   [v and not m for v, m in zip(violation, moving)])]
    else:
        groups = [("d < S_p", MOVING_COLOR, violation)]
    for name, color, mask in groups:
        for k, (a, b) in enumerate(intervals(t, mask, dt)):
            ax.axvspan(a, b, color=color, alpha=0.25, lw=0, label=name if k == 0 else None)
    if summary.get("d_min") is not None and summary.get("t_dmin") is not None:
        ax.plot([summary["t_dmin"]], [summary["d_min"]], "v", color="C0", ms=6,
                label=f"d_min {summary['d_min']:.3f} m at {summary['t_dmin']:.2f} s")
    title = (f"violations: {summary.get('n_violation', '?')}, "
             f"{fmt(summary.get('t_violation_moving'))} s moving, "
             f"{fmt(summary.get('t_intrusion_stopped'))} s stopped; "
             f"hindsight-unsafe {fmt(summary.get('t_unsafe'))} s")
    ax.set_ylim(bottom=min(0.0, min(d) if d else 0.0))
    label(ax, None, "distance [m]", title, **OUTSIDE)


def plot_alpha(ax, t, cols):
    ax.plot(t, numbers(cols["alpha"]), color="C0", lw=1.6, label="alpha (applied)")
    for name, style in [("alpha_guard", dict(color="C2", ls="--", lw=1.0)),
                        ("alpha_pred", dict(color="C3", ls=":", lw=1.2))]:
        if name in cols and present(cols[name]):
            ax.plot(t, numbers(cols[name]), label=name, **style)
    ax.set_ylim(-0.05, 1.1)
    label(ax, None, "speed scale alpha [1]", "speed scaling", **OUTSIDE)


def plot_state(ax, t, cols, dt, summary):
    states = cols["state"]
    seen = []
    for state, color in STATE_COLORS.items():
        spans = intervals(t, [s == state for s in states], dt)
        if spans:
            ax.broken_barh([(a, b - a) for a, b in spans], (0.0, 1.0), color=color, label=state)
            seen.append(state)
    # A cause's label takes about a sixth of the axis: a stop closer than that to the last
    # labelled one repeats its label only if the cause differs, then inside the band.
    min_gap = (t[-1] - t[0]) / 6.0 if len(t) > 1 else 0.0
    last_label = None
    for k, stop in enumerate(summary.get("stops", [])):
        t0 = stop.get("t_trigger")
        if t0 is None:
            continue
        ax.axvline(t0, color="k", lw=1.2, label="protective stop" if k == 0 else None)
        cause = stop.get("cause", "")
        if last_label is None or t0 - last_label[0] >= min_gap:
            ax.text(t0, 1.03, " " + cause, fontsize=7, va="bottom")
            last_label = (t0, cause)
        elif cause != last_label[1]:
            ax.text(t0, 0.5, " " + cause, fontsize=7, va="center",
                    bbox=dict(facecolor="white", alpha=0.8, lw=0, pad=1))
        if stop.get("t_resume") is not None:
            ax.axvline(stop["t_resume"], color="k", lw=0.8, ls=":",
                       label="resume" if k == 0 else None)
    attempts = summary.get("reroute_attempts", [])
    for accepted, marker, name in [(True, "^", "reroute accepted"),
                                   (False, "x", "reroute rejected")]:
        ts = [a["t"] for a in attempts if bool(a.get("accepted")) == accepted]
        if ts:
            ax.plot(ts, [0.75] * len(ts), marker, color="#0d47a1", ms=7, ls="none", label=name)
    contact = [ti for ti, c in zip(t, cols["contact"]) if c == "1"]
    if contact:
        ax.plot(contact, [0.25] * len(contact), "|", color="k", ms=12, mew=2,
                label=f"contact ({summary.get('n_contact', '?')})")
    ax.set_ylim(0, 1.3)
    ax.set_yticks([])
    label(ax, None, "state", "controller state, stops, reroutes, contacts", **OUTSIDE)


def fmt(v, digits=2):
    return "-" if v is None else f"{v:.{digits}f}"


def plot_prediction(ax, t, cols, dt, summary):
    p = summary.get("prediction", {})
    have = "pred_d_min" in cols and present(cols["pred_d_min"])
    if have:
        ax.plot(t, numbers(cols["pred_d_min"]), color="C4", lw=1.2,
                label="pred_d_min (robot to the regions)")
        ax.axhline(0.0, color="k", lw=0.6)
    if "fallback" in cols:
        for k, (a, b) in enumerate(intervals(t, [f == "1" for f in cols["fallback"]], dt)):
            ax.axvspan(a, b, color="0.6", alpha=0.4, lw=0,
                       label="reactive fallback" if k == 0 else None)
    horizons = p.get("horizons", {})
    if horizons:
        lines = ["horizon  coverage  radius   MPJPE"]
        for h in sorted(horizons, key=float):
            v = horizons[h]
            lines.append(f"{float(h):4.1f} s   {fmt(v.get('coverage'))}      "
                         f"{fmt(v.get('region_radius_mean'))} m  {fmt(v.get('mpjpe'), 3)} m")
        ax.text(0.01, 0.97, "\n".join(lines), transform=ax.transAxes, va="top", ha="left",
                family="monospace", fontsize=7,
                bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    latency = p.get("latency_ms", {})
    title = f"forecast: {p.get('forecaster', summary.get('forecaster', 'none'))}"
    if latency:
        title += f", latency {fmt(latency.get('mean'))} ms mean, {fmt(latency.get('max'))} ms max"
    title += " (table: whole-run values from summary.json)"
    if not have and not horizons:
        ax.text(0.5, 0.5, "no forecast in this run", transform=ax.transAxes, ha="center",
                va="center", color="0.4")
    label(ax, "time [s]", "distance [m]", title, **OUTSIDE)


def read_json(path):
    with open(path) as f:
        return json.load(f)


def read_or_exit(path, reader):
    """reader(path); on a missing or malformed file, the error naming it and exit code 2."""
    try:
        return reader(path)
    except (OSError, ValueError) as e:
        print(f"error: {path}: {e}", file=sys.stderr)
        sys.exit(2)


def read_predictions(path):
    """predictions.csv's columns (read_log's format), or None if the run wrote none."""
    if not os.path.exists(path):
        return None
    return read_log(path)


def rolling_mean(values, n):
    """The mean of each value and the n - 1 before it that are numbers (NaN if none)."""
    out = []
    for i in range(len(values)):
        window = [v for v in values[max(0, i - n + 1):i + 1] if v == v]
        out.append(sum(window) / len(window) if window else float("nan"))
    return out


def plot_forecast_quality(ax, preds, summary):
    t = numbers(preds["t"])
    period = t[1] - t[0] if len(t) > 1 else 0.04
    n = max(1, round(1.0 / period))  # one second of updates
    kappa = summary.get("prediction", {}).get("kappa")
    radius_ax = ax.twinx()
    horizons = sorted({c.split("_", 1)[1] for c in preds if c.startswith("coverage_")}, key=float)
    for k, h in enumerate(horizons):
        color = f"C{k}"
        ax.plot(t, rolling_mean(numbers(preds["coverage_" + h]), n), color=color, lw=1.3,
                label=f"coverage at {float(h):.1f} s")
        radius_ax.plot(t, numbers(preds["radius_" + h]), color=color, lw=0.9, ls="--",
                       label=f"radius at {float(h):.1f} s")
    ax.axhline(0.95, color="k", lw=0.6, ls=":", label="0.95")
    ax.set_ylim(-0.02, 1.05)
    radius_ax.set_ylabel("region radius [m] (dashed)", fontsize=8)
    radius_ax.set_ylim(bottom=0.0)
    handles, labels = ax.get_legend_handles_labels()
    more_handles, more_labels = radius_ax.get_legend_handles_labels()
    ax.legend(handles + more_handles, labels + more_labels, fontsize=7, loc="upper left",
              bbox_to_anchor=(1.06, 1.0), borderaxespad=0.0)
    sphere = f"kappa = {kappa} sigma spheres" if kappa else "the regions"
    ax.set_xlabel("time the forecast was made [s]")
    ax.set_ylabel("coverage (1 s mean)")
    ax.set_title(f"forecast per update: fraction of the 17 joints inside {sphere} at the "
                 f"horizon, and the regions' mean radius (predictions.csv)", fontsize=9)
    ax.grid(alpha=0.3)


def scenario_name(run_dir):
    """The resolved scenario's top-level name (the folder's name without one)."""
    try:
        with open(os.path.join(run_dir, "scenario.yaml")) as f:
            for line in f:
                if line.startswith("name:"):
                    return line[5:].strip().strip("\"'")
    except OSError:
        pass
    return os.path.basename(os.path.abspath(run_dir))


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    run_dir = argv[1]
    log_path = os.path.join(run_dir, "log.csv")
    summary_path = os.path.join(run_dir, "summary.json")
    cols = read_or_exit(log_path, read_log)
    summary = read_or_exit(summary_path, read_json)
    missing = [c for c in ("d", "S_p", "alpha", "state", "contact") if c not in cols]
    if missing:
        print(f"error: {log_path}: no column {', '.join(missing)}", file=sys.stderr)
        return 2
    t = numbers(cols["t"])
    if not t:
        print(f"error: {log_path}: no rows", file=sys.stderr)
        return 2
    dt = t[1] - t[0] if len(t) > 1 else 0.01

    preds = read_or_exit(os.path.join(run_dir, "predictions.csv"), read_predictions)
    if preds is not None and not preds["t"]:
        preds = None  # a run stopped before its first forecast

    ratios = [3, 2, 1.4, 2] + ([2] if preds is not None else [])
    fig, axes = plt.subplots(len(ratios), 1, figsize=(12.5, 9.5 + 2.2 * (len(ratios) - 4)),
                             sharex=True, gridspec_kw=dict(height_ratios=ratios))
    plot_separation(axes[0], t, cols, dt, summary)
    plot_alpha(axes[1], t, cols)
    plot_state(axes[2], t, cols, dt, summary)
    plot_prediction(axes[3], t, cols, dt, summary)
    if preds is not None:
        axes[3].set_xlabel("")  # the shared time axis is labelled once, at the bottom
        plot_forecast_quality(axes[4], preds, summary)
    axes[-1].set_xlim(t[0], t[-1] + dt)
    name = scenario_name(run_dir)
    status = "" if summary.get("complete", True) else "  INCOMPLETE: " + summary.get("error", "")
    fig.suptitle(f"{name}: controller {summary.get('controller_mode', '?')}, "
                 f"{summary.get('task_cycles', '?')} of {summary.get('cycles_nominal', '?')} "
                 f"nominal cycles, {summary.get('n_pstop', '?')} protective stops, "
                 f"{summary.get('n_contact', '?')} contacts{status}",
                 fontsize=10, color="k" if not status else "#b71c1c")
    save(fig, os.path.join(run_dir, "timeline.png"), dpi=90)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
