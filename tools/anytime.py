"""The anytime table and figure of issue 14: OPS per setting and time limit, beside the
authors' STRAP+DS at 360 s.

Usage: ``python -m tools.anytime --runs DIR... --paper-results CSV --out DOCS_DIR``. Rows
are ``dbrp bench`` rows (``runs.csv``), one run per scene and time limit; OPS is taken in
the authors' metric (``cost_paper``) over the scenes run at that limit, and the authors'
value over exactly the same scenes. A limit with fewer scenes than the full set (a
stratified sample) is marked with the count. Writes ``anytime.md`` and ``anytime.png``.
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

from planning.bench.metrics import esc, ops_range
from planning.bench.runs_io import read_runs

AUTHORS = "StrapGA+S_4b"
SETTINGS = (  # (label, phi, mode, grid as in the authors' results.csv)
    ("stationary, φ = 0.2, 100×100", 0.2, "stationary", "100.100"),
    ("mobile, φ = 0.2, 101×201", 0.2, "mobile", "101.201"),
    ("stationary, φ = 0.5, 100×100", 0.5, "stationary", "100.100"),
)


def _key(phi: float, mode: str, grid: str, n: int, sid: int) -> tuple:
    return (round(phi, 2), mode, grid, n, sid)


def _ops(costs: dict[tuple, float | None], phi: float) -> float | None:
    """OPS over the scenes in ``costs`` (None: unsolved), the paper's n range."""
    by_n: dict[int, list[float | None]] = defaultdict(list)
    for k, c in costs.items():
        by_n[k[3]].append(c)
    vals = []
    for n in ops_range(phi):
        cs = by_n.get(n, [])
        e = esc([c for c in cs if c is not None], len(cs))
        if e is None:
            return None
        vals.append(e)
    return float(np.mean(vals))


def load(runs_dirs: list[str], paper_csv: str):
    """``ours[(setting, limit)] = {scene key: cost or None}`` and the authors' costs."""
    ours: dict[tuple[int, float], dict[tuple, float | None]] = defaultdict(dict)
    for d in runs_dirs:
        for r in read_runs(Path(d) / "runs.csv"):
            if r["planner"] != "strap+ds" or r["budget"]:
                continue
            for si, (_, phi, mode, grid) in enumerate(SETTINGS):
                if r["mode"] == mode and r["grid"] == grid and abs(float(r["phi"]) - phi) < 1e-9:
                    k = _key(phi, mode, grid, int(r["n"]), int(r["scene_id"]))
                    cost = float(r["cost_paper"]) if r["solved"] == "1" else None
                    ours[(si, float(r["time_limit"]))][k] = cost
    theirs: dict[tuple, float | None] = {}
    with open(paper_csv, newline="") as fh:
        for r in csv.DictReader(fh):
            if r["alg"] != AUTHORS:
                continue
            k = _key(float(r["phi"]), r["mode"], r["grid"], int(r["n"]), int(r["scene_id"]))
            theirs[k] = float(r["cost"]) if r["solved"] == "1" else None
    return ours, theirs


def table(ours, theirs) -> tuple[str, dict]:
    limits = sorted({t for _, t in ours})
    head = "| setting | " + " | ".join(f"{t:g} s" for t in limits) + " | authors, 360 s |"
    lines = [head, "|---|" + "---:|" * (len(limits) + 1)]
    curves: dict[int, list[tuple[float, float, float]]] = {}
    for si, (label, phi, _, _) in enumerate(SETTINGS):
        cells, curve = [], []
        full = max((len(ours.get((si, t), {})) for t in limits), default=0)
        for t in limits:
            got = ours.get((si, t), {})
            o = _ops(got, phi) if got else None
            a = _ops({k: theirs.get(k) for k in got}, phi) if got else None
            if o is None or a is None:
                cells.append("—")
                continue
            mark = "" if len(got) == full else f" ({len(got)} scenes; authors {a:.2f})"
            cells.append(f"{o:.2f}{mark}")
            curve.append((t, o, a))
        allk = [k for k in theirs if k[0] == round(phi, 2) and k[1] == SETTINGS[si][2]]
        allk = [k for k in allk if k[2] == SETTINGS[si][3]]
        a_full = _ops({k: theirs[k] for k in allk}, phi)
        if not curve and a_full is None:
            continue  # a setting neither we nor the authors ran
        full_text = "—" if a_full is None else f"{a_full:.2f}"
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {full_text} |")
        curves[si] = curve
    return "\n".join(lines), curves


def figure(curves, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for si, ax in enumerate(axes):
        pts = curves.get(si, [])
        if pts:
            ts, os_, as_ = zip(*pts)
            ax.plot(ts, os_, "o-", label="our strap+ds")
            ax.plot(ts, as_, "k--", label="authors' STRAP+DS, 360 s (same scenes)")
        ax.set_xscale("log")
        ax.set_xlabel("time limit per scene (s)")
        ax.set_ylabel("OPS (lower is better)")
        ax.set_title(SETTINGS[si][0])
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", nargs="+", required=True)
    ap.add_argument("--paper-results", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    ours, theirs = load(args.runs, args.paper_results)
    text, curves = table(ours, theirs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "anytime.md").write_text(text + "\n")
    figure(curves, out / "anytime.png")
    print(text)


if __name__ == "__main__":
    main()
