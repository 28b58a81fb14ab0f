"""Benchmark report: Markdown tables (ESC per n, OPS, PIR, solved counts, win / tie / loss
against the authors, per-n scaling) and PNG figures from ``runs.csv`` files.

Metrics: ``cost`` is our true metric (docs/architecture.md "Cost"); ``cost_paper`` is the same
plan costed with the authors' compatibility metric (their ring numbering in mobile mode;
identical to ``cost`` when stationary). The authors' own costs (``results.csv``) are in their
metric, so they are compared against ``cost_paper``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from planning.bench.report_data import (  # re-exported: the report's public names
    Report,
    Run,
    Setting,
    esc_table,
    load_report,
    our_esc,
    solved_counts,
    their_esc,
    their_solved,
    typed_run,
    win_tie_loss,
)
from planning.bench.report_figures import plot_anytime, plot_vs_n
from planning.bench.report_tables import (  # re-exported: the report's public names
    esc_markdown,
    pir_markdown,
    scaling_markdown,
    setting_title,
    solved_markdown,
    time_limits,
    wtl_markdown,
)

__all__ = [
    "Report",
    "Run",
    "Setting",
    "esc_table",
    "load_report",
    "our_esc",
    "solved_counts",
    "their_esc",
    "their_solved",
    "typed_run",
    "win_tie_loss",
    "plot_anytime",
    "plot_vs_n",
    "esc_markdown",
    "pir_markdown",
    "scaling_markdown",
    "setting_title",
    "solved_markdown",
    "time_limits",
    "wtl_markdown",
    "report_markdown",
    "write_report",
]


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
        lines += [f"## {setting_title(s)} (time limit {time_limits(rep, s)})", ""]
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


def write_report(
    run_dirs: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike,
    paper_results: str | os.PathLike | None = None,
    title: str | None = None,
    figures: bool = True,
    command: str = "",
    bounds: bool = True,
) -> Path:
    """Write ``report.md`` (and the PNGs) under ``out_dir``; return the Markdown path.
    ``bounds``: the per-scene lower bounds (cached in each run folder) in the tables."""
    rep = load_report(run_dirs, paper_results, bounds)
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
