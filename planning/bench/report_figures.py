"""The benchmark report's PNG figures (matplotlib, optional: ``dbrp[plot]``): cost, actions
and seconds against n, and the anytime curves.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from planning.bench.metrics import mean_curve
from planning.bench.report_data import Report, Setting, mean_of
from planning.bench.report_tables import setting_title
from planning.bench.runs_io import BenchError
from planning.paper_results import OURS_TO_ALG, parse_grid


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise BenchError(
            "figures need matplotlib: pip install 'dbrp[plot]' (or pass --no-figures)"
        ) from None
    return plt


def _by_n(rep: Report, s: Setting, p: str, value) -> tuple[list[int], list[float]]:
    xs, ys = [], []
    for n in rep.ns(s):
        v = mean_of(
            value(r)
            for r in rep.runs
            if r.setting == s and r.planner == p and r.n == n and r.solved
        )
        if v is not None:
            xs.append(n)
            ys.append(v)
    return xs, ys


def _their_by_n(rep: Report, s: Setting, p: str, value) -> tuple[list[int], list[float]]:
    alg = OURS_TO_ALG.get(p)
    xs, ys = [], []
    for n in rep.ns(s):
        v = mean_of(
            value(pr)
            for pr in rep.paper
            if pr.alg == alg and pr.setting == s and pr.n == n and pr.solved
        )
        if v is not None:
            xs.append(n)
            ys.append(v)
    return xs, ys


def plot_vs_n(rep: Report, path: Path, quantity: str) -> Path:
    """One panel per setting: mean ``quantity`` (cost, actions, seconds) of solved runs against n,
    ours solid, the authors' dashed (mobile cost: both in the authors' metric)."""
    plt = _pyplot()
    from matplotlib.ticker import MaxNLocator

    settings = rep.settings
    fig, axes = plt.subplots(1, len(settings), figsize=(4.6 * len(settings), 3.8), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ours_val = {
        "cost": lambda r: r.cost_paper if r.setting[1] == "mobile" else r.cost,
        "actions": lambda r: r.actions,
        "seconds": lambda r: r.seconds,
    }[quantity]
    theirs_val = {
        "cost": lambda pr: pr.cost,
        "actions": lambda pr: pr.actions,
        "seconds": lambda pr: pr.seconds,
    }[quantity]
    for ax, s in zip(axes[0], settings):
        for k, p in enumerate(rep.planners(s)):
            c = colours[k % len(colours)]
            xs, ys = _by_n(rep, s, p, ours_val)
            ax.plot(xs, ys, "-o", color=c, label=f"{p} (ours)", ms=4)
            if rep.paper:
                xs, ys = _their_by_n(rep, s, p, theirs_val)
                if xs:
                    ax.plot(
                        xs, ys, "--x", color=c, alpha=0.7, label=f"{OURS_TO_ALG[p]} (authors)", ms=4
                    )
        ax.set_title(setting_title(s), fontsize=10)
        ax.set_xlabel("n objects")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ylabel = {
            "cost": "mean cost, solved" + (" (authors' metric)" if s[1] == "mobile" else ""),
            "actions": "mean actions, solved",
            "seconds": "mean run time [s], solved",
        }[quantity]
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    ncol = min(2 * len(settings), max(1, len(labels)))
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05 + 0.045 * math.ceil(len(labels) / ncol), 1, 1))
    fig.savefig(path, dpi=110, bbox_inches="tight")  # never crop the legend
    plt.close(fig)
    return path


def plot_anytime(rep: Report, path: Path, points: int = 200) -> Path | None:
    """Rows = settings, columns = n: mean incumbent cost (true metric) against time per
    planner, over its solved runs; dotted while some of them have no plan yet (the mean
    then covers fewer runs)."""
    plt = _pyplot()
    hist = [h for h in rep.histories if h.get("history") and h.get("solved")]
    if not hist:
        return None
    groups: dict[tuple, list] = defaultdict(list)
    for h in hist:
        s = (float(h["phi"]), h["mode"], parse_grid(h["grid"]))
        groups[(s, int(h["n"]), h["planner"])].append((h["history"], float(h["time_limit"])))
    settings = sorted({k[0] for k in groups})
    ns = sorted({k[1] for k in groups})
    fig, axes = plt.subplots(
        len(settings), len(ns), figsize=(2.9 * len(ns), 2.5 * len(settings)), squeeze=False
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    planners = rep.planners()
    for i, s in enumerate(settings):
        for j, n in enumerate(ns):
            ax = axes[i][j]
            drawn = False
            for k, p in enumerate(planners):
                g = groups.get((s, n, p))
                if not g:
                    continue
                tmax = max(t for _, t in g)
                times = np.linspace(0, tmax, points)
                mean, have = mean_curve([h for h, _ in g], times)
                full = have == len(g)  # every solved run holds a plan: the mean is over a fixed set
                c = colours[k % len(colours)]
                ax.plot(times, np.where(full, np.nan, mean), ":", color=c, lw=1.0)
                ax.plot(times, np.where(full, mean, np.nan), "-", color=c, label=p, lw=1.3)
                drawn = True
            if not drawn:
                ax.set_axis_off()
                continue
            ax.set_title(f"{setting_title(s)}, n={n}", fontsize=7)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if i == len(settings) - 1:
                ax.set_xlabel("time [s]", fontsize=8)
            if j == 0:
                ax.set_ylabel("mean incumbent cost", fontsize=8)
    handles, labels = [], []
    for row in axes:
        for ax in row:
            for hnd, lab in zip(*ax.get_legend_handles_labels()):
                if lab not in labels:
                    handles.append(hnd)
                    labels.append(lab)
    fig.legend(
        handles,
        labels,
        loc="lower center",
        ncol=min(6, max(1, len(labels))),
        fontsize=8,
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110, bbox_inches="tight")  # never crop the legend
    plt.close(fig)
    return path
