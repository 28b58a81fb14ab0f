"""Benchmark report: Markdown tables (ESC per n, OPS, PIR, solved counts, win / tie / loss
against the authors, per-n scaling) and PNG figures from ``runs.csv`` files.

Metrics: ``cost`` is our true metric (docs/architecture.md "Cost"); ``cost_paper`` is the same
plan costed with the authors' compatibility metric (their ring numbering in mobile mode;
identical to ``cost`` when stationary). The authors' own costs (``results.csv``) are in their
metric, so they are compared against ``cost_paper``.
"""

from __future__ import annotations

import math
import os
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planning.bench.metrics import compare, esc, mean_curve, ops, ops_range, pir
from planning.bench.runner import HISTORY_FILE, RUNS_FILE, BenchError, read_histories, read_runs
from planning.paper_results import OURS_TO_ALG, PaperRun, load_paper_runs, parse_grid

Setting = tuple[float, str, tuple[int, int]]  # (phi, mode, grid)


@dataclass(frozen=True)
class Run:
    """One of our runs, typed."""

    scene: str
    scene_id: int | None
    setting: Setting
    n: int
    planner: str
    seed: int
    time_limit: float
    solved: bool
    status: str
    cost: float | None
    cost_paper: float | None
    actions: int | None
    seconds: float | None
    first_s: float | None
    final_s: float | None

    @property
    def paper_key(self) -> tuple:
        return (*self.setting, self.n, self.scene_id)


@dataclass
class Report:
    runs: list[Run]
    paper: list[PaperRun] = field(default_factory=list)  # restricted to our scenes and planners
    histories: list[dict] = field(default_factory=list)

    @property
    def settings(self) -> list[Setting]:
        return sorted({r.setting for r in self.runs})

    def planners(self, setting: Setting | None = None) -> list[str]:
        order = ["strap+ds", "strap+ss", "strap", "mcts+ds", "mcts+ss", "mcts"]
        have = {r.planner for r in self.runs if setting is None or r.setting == setting}
        return [p for p in order if p in have] + sorted(have - set(order))

    def ns(self, setting: Setting) -> list[int]:
        return sorted({r.n for r in self.runs if r.setting == setting})


def _f(v: str | None) -> float | None:
    if v is None or str(v).strip() == "":
        return None
    x = float(v)
    return x if math.isfinite(x) else None


def _i(v: str | None) -> int | None:
    f = _f(v)
    return None if f is None else int(f)


def typed_run(row: dict, where: str) -> Run:
    try:
        return Run(
            scene=row["scene"],
            scene_id=_i(row.get("scene_id")),
            setting=(float(row["phi"]), row["mode"], parse_grid(row["grid"])),
            n=int(row["n"]),
            planner=row["planner"],
            seed=int(row["seed"]),
            time_limit=float(row["time_limit"]),
            solved=row["solved"] == "1",
            status=row.get("status", ""),
            cost=_f(row.get("cost")),
            cost_paper=_f(row.get("cost_paper")),
            actions=_i(row.get("actions")),
            seconds=_f(row.get("seconds")),
            first_s=_f(row.get("first_solution_seconds")),
            final_s=_f(row.get("final_cost_seconds")),
        )
    except (KeyError, ValueError) as exc:
        raise BenchError(f"{where}: bad or missing column ({exc})") from None


def load_report(
    run_dirs: Sequence[str | os.PathLike], paper_results: str | os.PathLike | None = None
) -> Report:
    """Our runs from each folder's ``runs.csv`` (the last row of a repeated run wins) plus the
    authors' rows for the same scenes and planners."""
    by_key: dict[tuple, Run] = {}
    histories: list[dict] = []
    for d in run_dirs:
        p = Path(d)
        path = p / RUNS_FILE if p.is_dir() else p
        if not path.exists():
            raise BenchError(f"{path}: no such file (give the folder `dbrp bench --out` wrote)")
        for k, row in enumerate(read_runs(path), start=2):
            r = typed_run(row, f"{path}: line {k}")
            by_key[(r.scene, r.planner, r.seed, r.time_limit, r.setting[1])] = r
        histories += read_histories(path.parent / HISTORY_FILE)
    runs = list(by_key.values())
    if not runs:
        raise BenchError(f"no runs in {', '.join(map(str, run_dirs))}")
    paper: list[PaperRun] = []
    if paper_results is not None:
        keys = {r.paper_key for r in runs if r.scene_id is not None}
        algs = {OURS_TO_ALG[p] for p in {r.planner for r in runs} if p in OURS_TO_ALG}
        paper = [
            pr
            for pr in load_paper_runs(paper_results)
            if pr.alg in algs and (pr.phi, pr.mode, pr.grid, pr.n, pr.scene_id) in keys
        ]
    return Report(runs, paper, histories)


# ----------------------------------------------------------------------------- numbers


def esc_table(costs: dict[int, list[float]], totals: dict[int, int]) -> dict[int, float | None]:
    return {n: esc(costs.get(n, []), totals[n]) for n in totals}


def our_esc(
    rep: Report, setting: Setting, planner: str, paper_metric: bool
) -> dict[int, float | None]:
    costs: dict[int, list[float]] = defaultdict(list)
    totals: dict[int, int] = defaultdict(int)
    for r in rep.runs:
        if r.setting == setting and r.planner == planner:
            totals[r.n] += 1
            c = r.cost_paper if paper_metric else r.cost
            if r.solved and c is not None:
                costs[r.n].append(c)
    return esc_table(costs, totals)


def their_esc(rep: Report, setting: Setting, planner: str) -> dict[int, float | None]:
    alg = OURS_TO_ALG.get(planner)
    costs: dict[int, list[float]] = defaultdict(list)
    totals: dict[int, int] = defaultdict(int)
    for pr in rep.paper:
        if pr.alg == alg and pr.setting == setting:
            totals[pr.n] += 1
            if pr.solved and pr.cost is not None:
                costs[pr.n].append(pr.cost)
    return esc_table(costs, totals)


def solved_counts(rep: Report, setting: Setting, planner: str) -> dict[int, tuple[int, int]]:
    out: dict[int, list[int]] = defaultdict(lambda: [0, 0])
    for r in rep.runs:
        if r.setting == setting and r.planner == planner:
            out[r.n][1] += 1
            out[r.n][0] += r.solved
    return {n: (a, b) for n, (a, b) in out.items()}


def their_solved(rep: Report, setting: Setting, planner: str) -> dict[int, tuple[int, int]]:
    alg = OURS_TO_ALG.get(planner)
    out: dict[int, list[int]] = defaultdict(lambda: [0, 0])
    for pr in rep.paper:
        if pr.alg == alg and pr.setting == setting:
            out[pr.n][1] += 1
            out[pr.n][0] += pr.solved
    return {n: (a, b) for n, (a, b) in out.items()}


def win_tie_loss(rep: Report, setting: Setting, planner: str) -> dict[str, int]:
    """Per scene (and seed): our cost_paper against the authors' matching planner."""
    alg = OURS_TO_ALG.get(planner)
    theirs = {
        (pr.phi, pr.mode, pr.grid, pr.n, pr.scene_id): (pr.cost if pr.solved else None)
        for pr in rep.paper
        if pr.alg == alg and pr.setting == setting
    }
    out = {"win": 0, "tie": 0, "loss": 0, "both-unsolved": 0}
    for r in rep.runs:
        if r.setting == setting and r.planner == planner and r.paper_key in theirs:
            out[compare(r.cost_paper if r.solved else None, theirs[r.paper_key])] += 1
    return out


# ----------------------------------------------------------------------------- markdown


def _num(v: float | None, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def setting_title(s: Setting) -> str:
    phi, mode, grid = s
    return f"φ = {phi:g}, {mode}, {grid[0]}×{grid[1]}"


def _time_limits(rep: Report, setting: Setting) -> str:
    tl = sorted({r.time_limit for r in rep.runs if r.setting == setting})
    return ", ".join(f"{t:g} s" for t in tl)


def esc_markdown(rep: Report, s: Setting) -> list[str]:
    ns = rep.ns(s)
    rng = ops_range(s[0])
    mobile = s[1] == "mobile"
    lines = [
        f"ESC(n) = mean cost over solved scenes ÷ success rate; OPS = mean ESC over "
        f"n = {rng[0]}..{rng[-1]}. "
        + (
            "Mobile: *true* is our perimeter metric, *authors'* is their ring numbering "
            "(`PaperRingMetric`); the authors' published costs are in their metric, so compare "
            "like with like."
            if mobile
            else "Stationary: both metrics are Euclidean, so one column serves ours and theirs."
        ),
        "",
        "| planner | run by | metric | " + " | ".join(f"n={n}" for n in ns) + " | OPS |",
        "|---|---|---|" + "---:|" * (len(ns) + 1),
    ]
    partial = False
    for p in rep.planners(s):
        rows = [("ours", "true" if mobile else "Euclidean", our_esc(rep, s, p, False))]
        if mobile:
            rows.append(("ours", "authors'", our_esc(rep, s, p, True)))
        if rep.paper and p in OURS_TO_ALG:
            rows.append(
                (
                    f"authors ({OURS_TO_ALG[p]})",
                    "authors'" if mobile else "Euclidean",
                    their_esc(rep, s, p),
                )
            )
        for who, metric, e in rows:
            o, complete = ops({n: e.get(n) for n in rng}, rng)
            partial |= o is not None and not complete
            cell = _num(o) + ("" if complete or o is None else "*")
            lines.append(
                f"| {p} | {who} | {metric} | "
                + " | ".join(_num(e.get(n)) for n in ns)
                + f" | {cell} |"
            )
    if partial:
        lines += [
            "",
            f"\\* over the n of {rng[0]}..{rng[-1]} present and solved only: not the paper's OPS.",
        ]
    return lines + [""]


def pir_markdown(rep: Report, s: Setting) -> list[str]:
    rng = ops_range(s[0])
    metric = s[1] == "mobile"  # compare on the authors' metric where it differs
    planners = rep.planners(s)
    ours = {p: ops({n: our_esc(rep, s, p, metric).get(n) for n in rng}, rng) for p in planners}
    lines = [
        "PIR(B over A) = (OPS_A − OPS_B) / OPS_A, in %, on our runs"
        + (" (authors' metric)" if metric else "")
        + "; rows B, columns A.",
        "",
        "| B \\ A | " + " | ".join(planners) + " |",
        "|---|" + "---:|" * len(planners),
    ]
    partial = False
    for b in planners:
        cells = []
        for a in planners:
            v = pir(ours[a][0], ours[b][0])
            mark = "" if ours[a][1] and ours[b][1] else "*"
            partial |= bool(mark) and v is not None and a != b
            cells.append("—" if v is None or a == b else f"{100 * v:+.1f}{mark}")
        lines.append(f"| {b} | " + " | ".join(cells) + " |")
    if rep.paper:
        theirs = {
            p: ops({n: their_esc(rep, s, p).get(n) for n in rng}, rng)
            for p in planners
            if p in OURS_TO_ALG
        }
        lines += [
            "",
            "Ours against the authors' same planner, on the same scenes: PIR(ours over theirs) in % "
            "(positive: our OPS is lower).",
            "",
            "| planner | OPS ours | OPS authors | PIR |",
            "|---|---:|---:|---:|",
        ]
        for p, (ot, okt) in theirs.items():
            oo, oko = ours[p]
            v = pir(ot, oo)
            mark = "" if okt and oko else "*"
            partial |= bool(mark) and v is not None
            lines.append(
                f"| {p} | {_num(oo)}{'' if oko or oo is None else '*'} | "
                f"{_num(ot)}{'' if okt or ot is None else '*'} | "
                f"{'—' if v is None else f'{100 * v:+.1f}{mark}'} |"
            )
    if partial:
        lines += [
            "",
            f"\\* from OPS over fewer n than {rng[0]}..{rng[-1]} (missing or unsolved n): "
            "not the paper's PIR.",
        ]
    return lines + [""]


def solved_markdown(rep: Report, s: Setting) -> list[str]:
    ns = rep.ns(s)
    lines = [
        "Solved / runs per n" + (" (authors' in brackets, same scenes)" if rep.paper else "") + ".",
        "",
        "| planner | " + " | ".join(f"n={n}" for n in ns) + " |",
        "|---|" + "---:|" * len(ns),
    ]
    for p in rep.planners(s):
        ours, theirs = solved_counts(rep, s, p), their_solved(rep, s, p)
        cells = []
        for n in ns:
            a, b = ours.get(n, (0, 0))
            c = f"{a}/{b}"
            if n in theirs:
                c += f" ({theirs[n][0]}/{theirs[n][1]})"
            cells.append(c)
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return lines + [""]


def wtl_markdown(rep: Report, s: Setting) -> list[str]:
    if not rep.paper:
        return []
    lines = [
        "Per scene, our cost (authors' metric) against the authors' matching planner: win = ours "
        "cheaper, tie = within 1e-6, a solved run beats an unsolved one.",
        "",
        "| ours | authors' | wins | ties | losses | both unsolved |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for p in rep.planners(s):
        if p not in OURS_TO_ALG:
            continue
        w = win_tie_loss(rep, s, p)
        lines.append(
            f"| {p} | {OURS_TO_ALG[p]} | {w['win']} | {w['tie']} | {w['loss']} | {w['both-unsolved']} |"
        )
    return lines + [""]


def _mean(vals: Iterable[float | None]) -> float | None:
    v = [x for x in vals if x is not None]
    return float(np.mean(v)) if v else None


def scaling_markdown(rep: Report, s: Setting) -> list[str]:
    lines = [
        "Per n: mean cost (true metric), actions and times over solved runs; seconds over all runs.",
        "",
        "| planner | n | solved | mean cost | mean actions | mean s | first plan s | final cost s | invalid / errors |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for p in rep.planners(s):
        for n in rep.ns(s):
            rs = [r for r in rep.runs if r.setting == s and r.planner == p and r.n == n]
            if not rs:
                continue
            ok = [r for r in rs if r.solved]
            bad = sum(r.status in ("invalid", "error") for r in rs)
            lines.append(
                f"| {p} | {n} | {len(ok)}/{len(rs)} | {_num(_mean(r.cost for r in ok))} | "
                f"{_num(_mean(r.actions for r in ok), 1)} | {_num(_mean(r.seconds for r in rs))} | "
                f"{_num(_mean(r.first_s for r in ok))} | {_num(_mean(r.final_s for r in ok))} | {bad} |"
            )
    return lines + [""]


def report_markdown(rep: Report, title: str, figures: Sequence[str] = (), command: str = "") -> str:
    total = len(rep.runs)
    lines = [
        f"# {title}",
        "",
        f"{total} runs, {sum(r.solved for r in rep.runs)} solved, "
        f"{sum(r.status == 'invalid' for r in rep.runs)} invalid plans, "
        f"{sum(r.status == 'error' for r in rep.runs)} planner errors. Every plan was replayed by "
        "`planning.validate` before it counted.",
    ]
    if rep.paper:
        lines += [
            "",
            f"Authors' numbers: {len(rep.paper)} rows of their `results.csv` for the same scenes "
            "(N_buf = 4; their runs had 360 s each on their CPU).",
        ]
    if command:
        lines += ["", "```", command, "```"]
    lines.append("")
    for s in rep.settings:
        lines += [f"## {setting_title(s)} (time limit {_time_limits(rep, s)})", ""]
        lines += ["### ESC and OPS", ""] + esc_markdown(rep, s)
        lines += ["### PIR", ""] + pir_markdown(rep, s)
        lines += ["### Solved", ""] + solved_markdown(rep, s)
        w = wtl_markdown(rep, s)
        if w:
            lines += ["### Against the authors, scene by scene", ""] + w
        lines += ["### Per n (scaling)", ""] + scaling_markdown(rep, s)
    if figures:
        lines += ["## Figures", ""] + [f"![{Path(f).stem}]({Path(f).name})" for f in figures] + [""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- figures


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
        v = _mean(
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
        v = _mean(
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


def write_report(
    run_dirs: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike,
    paper_results: str | os.PathLike | None = None,
    title: str | None = None,
    figures: bool = True,
    command: str = "",
) -> Path:
    """Write ``report.md`` (and the PNGs) under ``out_dir``; return the Markdown path."""
    rep = load_report(run_dirs, paper_results)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs: list[str] = []
    if figures:
        for q in ("cost", "actions", "seconds"):
            figs.append(str(plot_vs_n(rep, out / f"{q}_vs_n.png", q)))
        a = plot_anytime(rep, out / "anytime.png")
        if a is not None:
            figs.append(str(a))
    md = report_markdown(rep, title or f"Benchmark: {out.name}", figs, command)
    path = out / "report.md"
    from planning.atomic import write_text_atomic

    write_text_atomic(path, md)
    return path
